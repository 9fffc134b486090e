#pragma once
// Virtual Model Control (paper §II-B, SPEC §5, equations (1)-(2) reconstructed).
//
// A virtual spring pulls the block P toward a carrot point G on the floor, in the goal's
// direction and at most `carrot` horizontally from P:
//   G = P_xy + min(carrot, |target - P_xy|) * dir(target - P_xy),  G_z = 0
//   s = b1^T r_{G/P} / |r_{G/P}|                                            (1)
//   u = sat( K / (1 - |s| + eps) * b1^T (r_{P/D} x r_{G/P}) ),  sat = clip to [-1, 1]  (2)
// b1 = axle direction (world), r_{P/D} = block position from its foot on the axle.
// b1^T (r_{P/D} x F) is the moment about the axle of a spring force F ~ r_{G/P} on P,
// so u turns the block toward G. s = +-1 with the axle pointing at G (singular: the
// spring has no moment about the axle), 0 with the axle across; the 1/(1 - |s| + eps)
// factor stiffens the spring near the singularity so the ball "snaps out".
// VMC reads the true state (as the paper's simulation did), not the IMU.
#include <string>

#include "common/field_list.hpp"
#include "controllers/controller.hpp"
#include "dynamics/rolling_ball.hpp"

namespace fizzy {

struct VmcOptions {
  double K = 30.0;        // nominal stiffness, command per m^2 (see docs/vmc.md sweep)
  double epsilon = 0.5;   // 0 < eps < 1 (see docs/vmc.md sweep)
  double carrot = 1.0;    // m, horizontal reach of the carrot point
  bool stiffen = true;    // apply the 1/(1 - |s| + eps) factor (off: plain gain K)

  bool IsValid(std::string* why = nullptr) const;
  // The JSON fields, once (common/field_list.hpp): the Python keywords and the design
  // search's objective record read and write them.
  static constexpr auto Fields() {
    using F = VmcOptions;
    using json_fields::field;
    return std::tuple{field("K", &F::K), field("epsilon", &F::epsilon), field("carrot", &F::carrot),
                      field("stiffen", &F::stiffen)};
  }
};

struct VmcTerms {
  double s = 0.0;        // singularity index (1)
  double moment = 0.0;   // b1^T (r_{P/D} x r_{G/P}), m^2
  double gain = 0.0;     // K / (1 - |s| + eps) or K
  double u = 0.0;        // saturated command (2)
};

// Terms of (1)-(2) at state x for the target.
VmcTerms vmc_terms(const Model& model, const VmcOptions& o, const StateVector& x,
                   const Vec2& target);

class VmcController final : public Controller {
 public:
  explicit VmcController(const VmcOptions& options = {});
  double command(const GoalTask& task) override;
  std::string name() const override { return "vmc"; }
  const VmcOptions& options() const { return options_; }

 private:
  VmcOptions options_;
};

}  // namespace fizzy
