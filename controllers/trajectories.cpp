#include "controllers/trajectories.hpp"

#include <cmath>
#include <stdexcept>

#include "dynamics/hybrid_ball.hpp"

namespace fizzy {

TrajectoryRecorder::TrajectoryRecorder(const Model& model, const TaskOptions& task,
                                       const std::vector<TrialSpec>& trials, ContactModel contact)
    : contact_(contact), states_(trials.size()), centres_(trials.size()), commands_(trials.size()) {
  const double R = model.design().R;
  for (std::size_t i = 0; i < trials.size(); ++i) {
    StateVector x0 = sample_task_start(model, task, trials[i].seed).x0;
    normalize_quaternion(x0);
    states_[i].push_back(x0);
    if (contact_ == ContactModel::kHybrid) {
      // The start is the rolling touchdown state: z = R, v_O = w x R e_z.
      CentreMotion c;
      c.z = R;
      c.v = Vec3(R * x0[kWy], -R * x0[kWx], 0.0);
      centres_[i].push_back(c);
    }
  }
}

TickObserver TrajectoryRecorder::observer() {
  return [this](long i, const GoalTask& task, double u) {
    const auto k = static_cast<std::size_t>(i);
    states_[k].push_back(task.state());
    commands_[k].push_back(u);
    if (contact_ == ContactModel::kHybrid) centres_[k].push_back(task.simulator().centre_motion());
  };
}

void write_trajectories_csv(std::ostream& o, const Model& model,
                            const std::vector<TrialResult>& results,
                            const TrajectoryRecorder& recorder, double dt) {
  const bool hybrid = recorder.contact() == ContactModel::kHybrid;
  o << "trial,goal,success,target_x,target_y,tick,t,x,y,qw,qx,qy,qz,phi,wx,wy,wz,phidot,"
       "u,energy,normal_force,friction_ratio"
    << (hybrid ? ",mode,z,vx,vy,vz\n" : "\n");
  o.precision(9);
  for (std::size_t i = 0; i < results.size(); ++i) {
    const TrialResult& r = results[i];
    const auto& xs = recorder.states(i);
    const auto& us = recorder.commands(i);
    if (us.empty() || xs.size() != us.size() + 1 ||
        (hybrid && recorder.centres(i).size() != xs.size())) {
      throw std::logic_error("trajectory recorder: trial " + std::to_string(i) + " was not recorded");
    }
    for (std::size_t k = 0; k < xs.size(); ++k) {
      const bool last = k + 1 == xs.size();
      const StateVector& x = xs[k];
      const double u = us[last ? k - 1 : k];
      o << i << "," << r.group << "," << (r.success ? 1 : 0) << "," << r.target.x() << ","
        << r.target.y() << "," << k << "," << (last ? r.time : static_cast<double>(k) * dt);
      for (int j = 0; j < x.size(); ++j) o << "," << x[j];
      if (!hybrid) {
        const ContactForce cf = contact_force(model, x, u);
        o << "," << u << "," << energy(model, x) << "," << cf.normal << "," << cf.friction_ratio << "\n";
        continue;
      }
      // The hybrid state of the row (the work integrals do not enter the energy or the
      // force), and the floor force of its mode (H4). In sliding the slip direction is
      // v_C's own; the hint matters only at zero slip, where the simulator's is not recorded.
      const CentreMotion& c = recorder.centres(i)[k];
      HybridVector h = HybridVector::Zero();
      h.head<11>() = x;
      h[kZ] = c.z;
      h.segment<3>(kVx) = c.v;
      HybridVector hd;
      HybridContact hc;
      const Vec3 slip = slip_velocity(model, h);
      const Vec2 hint = slip.head<2>().norm() > 0 ? Vec2(slip.head<2>().normalized()) : Vec2::UnitX();
      // The mode was resolved under the command of the tick that ended at this row (none,
      // u = 0, at the start): its force is the one under that command; the row's own u
      // takes effect (and may switch the mode) only as the next tick starts.
      const double u_mode = k == 0 ? 0.0 : us[k - 1];
      hybrid_derivative(model, h, u_mode, c.mode, hint, hd, &hc);
      o << "," << u << "," << hybrid_energy(model, h) << "," << hc.normal << ",";
      if (std::isfinite(hc.friction_ratio)) o << hc.friction_ratio;
      else o << "inf";
      o << "," << to_string(c.mode) << "," << c.z << "," << c.v.x() << "," << c.v.y() << ","
        << c.v.z() << "\n";
    }
  }
}

}  // namespace fizzy
