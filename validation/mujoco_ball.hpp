#pragma once
// MuJoCo 2.2.2 reference backend behind the BallSimulator interface (docs/validation.md §2).
//
// MuJoCo layout of the model built by validation/mjcf.hpp (nq = 8, nv = 7):
//   qpos = [p_WO (3, world), q_WB (4, w x y z, body -> world), phi]
//   qvel = [v_WO (3, world), w_WB_B (3, shell BODY frame), phidot]
// Reduced state (dynamics/rolling_ball.hpp) = [x, y, q, phi, w_WB_W, phidot]. Mapping:
//   reduced -> MuJoCo: z_O = R - depth (the contact's equilibrium sink, found at reset),
//                      v_WO = w_WB_W x (R e_z) (rolling), w_WB_B = R_WB^T w_WB_W;
//   MuJoCo -> reduced: drop z_O and v_WO (the projection forgets hop height and slip),
//                      w_WB_W = R_WB w_WB_B.
// MuJoCo steps at a fixed timestep with the command held (zero-order hold); the last step
// before a target time is shortened so that time() lands on it exactly.
#include <memory>

#include "dynamics/simulator.hpp"
#include "validation/mjcf.hpp"

struct mjModel_;
struct mjData_;

namespace fizzy {

// MuJoCo positions/velocities of the reduced state (the mapping above), and back.
struct MjState {
  double qpos[8];
  double qvel[7];
};
MjState reduced_to_mujoco(const Model& model, const StateVector& x, double z_O);
StateVector mujoco_to_reduced(const double* qpos, const double* qvel);

class MujocoBall final : public BallSimulator {
 public:
  // Builds and compiles the MJCF of model's design. `model` must outlive the ball.
  MujocoBall(const Model& model, const MujocoOptions& options);
  ~MujocoBall() override;
  MujocoBall(const MujocoBall&) = delete;
  MujocoBall& operator=(const MujocoBall&) = delete;

  // Places O at the contact's equilibrium depth below R (vertical acceleration zero at
  // this state), so a rolling start has no vertical transient.
  void reset(const StateVector& x, double t = 0.0) override;
  void set_control(double u, double t_hold) override;
  // The stop function is evaluated after each MuJoCo step; the crossing time and state are
  // interpolated linearly inside the step (the MuJoCo data stays at the step's end).
  bool advance(double t_target, const StopFunction* stop = nullptr) override;

  const StateVector& state() const override { return x_; }
  double time() const override { return t_; }
  double control() const override { return u_; }
  // lift_off: no active contact or N <= 0; friction_exceeded: slip speed > skid_speed.
  const ContactEvents& contact_events() const override { return events_; }
  const Model& model() const override { return model_; }
  // Flight without an active contact (N = 0), sliding while the contact point slips
  // faster than skid_speed, rolling otherwise; z and v of O are MuJoCo's own.
  CentreMotion centre_motion() const override;
  // normal_force() and friction_ratio() (F_C and tangential are not kept).
  ContactForce floor_force() const override;
  // slip_speed(), height() - R, energy() and contact_stats().
  std::optional<MeasuredContact> measured_contact() const override;

  const MujocoOptions& options() const { return options_; }
  // Measured on every MuJoCo step since reset().
  const ContactStats& contact_stats() const { return stats_; }
  double height() const;            // z_O, m
  Vec3 centre_velocity() const;     // v_WO, m/s
  double slip_speed() const;        // current contact-point slip speed, m/s
  double equilibrium_depth() const { return depth_; }  // sink found at the last reset, m
  // Floor force at the start of the last step: normal N (0 without contact) and
  // |F_t| / (mu N) (<= 1 inside MuJoCo's friction cone; +inf without contact).
  double normal_force() const { return normal_; }
  double friction_ratio() const { return friction_ratio_; }
  // MuJoCo's own energy (kinetic + gravity potential, floor z = 0) of the current data.
  double energy() const;
  const mjModel_* mj_model() const { return m_; }

 private:
  void step(double h);
  void record_contact(double t);
  double find_equilibrium_height(const StateVector& x);

  const Model& model_;
  MujocoOptions options_;
  mjModel_* m_ = nullptr;
  mjData_* d_ = nullptr;
  StateVector x_ = StateVector::Zero();
  double t_ = 0.0;        // reported time (interpolated after a stop)
  double t_int_ = 0.0;    // time of the MuJoCo data
  double u_ = 0.0, t_hold_ = 0.0, depth_ = 0.0, normal_ = 0.0, friction_ratio_ = 0.0;
  ContactEvents events_;
  ContactStats stats_;
};

}  // namespace fizzy
