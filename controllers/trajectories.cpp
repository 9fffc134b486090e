#include "controllers/trajectories.hpp"

#include <stdexcept>

namespace fizzy {

TrajectoryRecorder::TrajectoryRecorder(const Model& model, const TaskOptions& task,
                                       const std::vector<TrialSpec>& trials)
    : states_(trials.size()), commands_(trials.size()) {
  for (std::size_t i = 0; i < trials.size(); ++i) {
    StateVector x0 = sample_task_start(model, task, trials[i].seed).x0;
    normalize_quaternion(x0);
    states_[i].push_back(x0);
  }
}

TickObserver TrajectoryRecorder::observer() {
  return [this](long i, const GoalTask& task, double u) {
    const auto k = static_cast<std::size_t>(i);
    states_[k].push_back(task.state());
    commands_[k].push_back(u);
  };
}

void write_trajectories_csv(std::ostream& o, const Model& model,
                            const std::vector<TrialResult>& results,
                            const TrajectoryRecorder& recorder, double dt) {
  o << "trial,goal,success,target_x,target_y,tick,t,x,y,qw,qx,qy,qz,phi,wx,wy,wz,phidot,"
       "u,energy,normal_force,friction_ratio\n";
  o.precision(9);
  for (std::size_t i = 0; i < results.size(); ++i) {
    const TrialResult& r = results[i];
    const auto& xs = recorder.states(i);
    const auto& us = recorder.commands(i);
    if (us.empty() || xs.size() != us.size() + 1) {
      throw std::logic_error("trajectory recorder: trial " + std::to_string(i) + " was not recorded");
    }
    for (std::size_t k = 0; k < xs.size(); ++k) {
      const bool last = k + 1 == xs.size();
      const StateVector& x = xs[k];
      const double u = us[last ? k - 1 : k];
      const ContactForce cf = contact_force(model, x, u);
      o << i << "," << r.group << "," << (r.success ? 1 : 0) << "," << r.target.x() << ","
        << r.target.y() << "," << k << "," << (last ? r.time : static_cast<double>(k) * dt);
      for (int j = 0; j < x.size(); ++j) o << "," << x[j];
      o << "," << u << "," << energy(model, x) << "," << cf.normal << "," << cf.friction_ratio << "\n";
    }
  }
}

}  // namespace fizzy
