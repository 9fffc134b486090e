#include "controllers/vmc.hpp"

#include <algorithm>
#include <cmath>

#include "common/error.hpp"

namespace fizzy {

bool VmcOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* msg) {
    if (why) *why = msg;
    return false;
  };
  if (!(K > 0 && std::isfinite(K))) return fail("K must be > 0");
  if (!(epsilon > 0 && epsilon < 1)) return fail("epsilon must be in (0, 1)");
  if (!(carrot > 0 && std::isfinite(carrot))) return fail("carrot must be > 0");
  return true;
}

VmcTerms vmc_terms(const Model& model, const VmcOptions& o, const StateVector& x,
                   const Vec2& target) {
  const Kinematics k = kinematics(model, x);
  // P in world: O = (x, y, R) plus p_OP.
  const Vec3 p_WP(x[kX] + k.p_OP.x(), x[kY] + k.p_OP.y(), model.design().R + k.p_OP.z());
  const Vec2 to_goal = target - p_WP.head<2>();
  const double dist = to_goal.norm();
  Vec3 p_WG(p_WP.x(), p_WP.y(), 0.0);
  if (dist > 0.0) p_WG.head<2>() += std::min(o.carrot, dist) / dist * to_goal;
  const Vec3 r_GP = p_WG - p_WP;  // r_{G/P}: from P to G
  VmcTerms t;
  const double n = r_GP.norm();
  t.s = n > 0.0 ? k.e1.dot(r_GP) / n : 0.0;
  t.moment = k.e1.dot(k.rho.cross(r_GP));
  t.gain = o.stiffen ? o.K / (1.0 - std::abs(t.s) + o.epsilon) : o.K;
  t.u = std::clamp(t.gain * t.moment, -1.0, 1.0);
  return t;
}

VmcController::VmcController(const VmcOptions& options) : options_(options) {
  std::string why;
  if (!options_.IsValid(&why)) throw InputError("VMC options: " + why);
}

double VmcController::command(const GoalTask& task) {
  return vmc_terms(task.model(), options_, task.state(), task.target()).u;
}

}  // namespace fizzy
