#pragma once
// Full-state trajectories of evaluation trials, for `fizzy evaluate --trajectories` (the
// figure scripts, `fizzy view`, the report animations). Recorded through the evaluation
// harness's per-tick observer, so the harness itself is unchanged and a recorded run gives
// the same results as an unrecorded one.
//
// CSV (one block of rows per trial, one row per control tick, the first at t = 0):
//   trial,goal,success,target_x,target_y,tick,t,x,y,qw,qx,qy,qz,phi,wx,wy,wz,phidot,
//   u,energy,normal_force,friction_ratio
// The first nine columns are the path format the figure scripts read. u is the command in
// force from the row's time on (the last row repeats the one before); energy and the
// contact columns are the reduced model's (dynamics/rolling_ball.hpp) at the row's state
// and command, as `fizzy simulate` writes them.
//
// Under the hybrid contact model (`evaluate --contact hybrid`) the columns
//   mode,z,vx,vy,vz
// follow, as in `fizzy simulate --contact hybrid`: the contact mode after the tick
// (rolling, sliding, flight), the height of O and its world velocity; energy and the
// contact columns are then the hybrid model's (dynamics/hybrid_ball.hpp: energy with the
// height and v_O; the floor force of the row's mode under the command the mode was
// resolved with, i.e. the previous row's u, as `simulate` samples it; 0 and inf in
// flight). The first row is the start the harness resets to: the rolling touchdown state.
#include <ostream>
#include <vector>

#include "controllers/evaluation.hpp"

namespace fizzy {

class TrajectoryRecorder {
 public:
  // One slot per trial, with its start state (the harness's own start: the sampled
  // touchdown state, quaternion normalized as the simulator's reset does).
  // With contact = kHybrid the recorder also keeps the simulator's centre motion
  // (BallSimulator::centre_motion) after every tick, and the CSV gains the mode columns.
  TrajectoryRecorder(const Model& model, const TaskOptions& task, const std::vector<TrialSpec>& trials,
                     ContactModel contact = kTaskContactModel);

  // For EvaluationOptions::on_tick. Each trial's slot is written only by the worker that
  // runs it, so the observer is safe with any thread count.
  TickObserver observer();

  // States at t = 0 and after every tick, and the command of every tick, of trial i.
  const std::vector<StateVector>& states(std::size_t i) const { return states_[i]; }
  const std::vector<double>& commands(std::size_t i) const { return commands_[i]; }
  // Centre motion at t = 0 and after every tick (hybrid only; empty otherwise).
  const std::vector<CentreMotion>& centres(std::size_t i) const { return centres_[i]; }
  ContactModel contact() const { return contact_; }

 private:
  ContactModel contact_;
  std::vector<std::vector<StateVector>> states_;
  std::vector<std::vector<CentreMotion>> centres_;
  std::vector<std::vector<double>> commands_;
};

// Writes the CSV above. `results` are run_trials' results for the recorder's trials;
// control_dt is the task's tick (row times k dt, the last row at the arrival time).
void write_trajectories_csv(std::ostream& out, const Model& model,
                            const std::vector<TrialResult>& results,
                            const TrajectoryRecorder& recorder, double control_dt);

}  // namespace fizzy
