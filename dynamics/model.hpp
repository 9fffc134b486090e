#pragma once
// The const model: a validated Design plus the quantities derived from it once.
// Shared read-only by every rollout (like MuJoCo's mjModel); rollouts own only a state.
#include <cmath>

#include "dynamics/design.hpp"

namespace fizzy {

class Model {
 public:
  // Validates the design (throws InputError) and derives the constants below.
  explicit Model(const Design& design);

  const Design& design() const { return design_; }

  // Derived constants (SI).
  double m_total() const { return m_total_; }          // m_s + m_a + m_b
  double shell_inertia() const { return I_shell_; }    // k m_s R^2 about any axis through O
  double axle_length() const { return L_axle_; }       // 2 sqrt(R^2 - b^2)
  double axle_inertia() const { return I_axle_; }      // m_a L^2 / 12 about axes normal to e1
  bool dc_motor() const { return design_.no_load_speed.has_value(); }
  double inv_no_load_speed() const { return inv_w0_; } // 1/no_load_speed (0 for ideal)

 private:
  Design design_;
  double m_total_ = 0, I_shell_ = 0, L_axle_ = 0, I_axle_ = 0, inv_w0_ = 0;
};

inline Model::Model(const Design& design) : design_(design) {
  validate(design_);
  const Design& d = design_;
  m_total_ = d.m_s + d.m_a + d.m_b;
  I_shell_ = (d.shell_inertia == ShellInertia::kThin ? 2.0 / 3.0 : 2.0 / 5.0) * d.m_s * d.R * d.R;
  L_axle_ = 2.0 * std::sqrt(d.R * d.R - d.b * d.b);
  I_axle_ = d.m_a * L_axle_ * L_axle_ / 12.0;
  inv_w0_ = d.no_load_speed ? 1.0 / *d.no_load_speed : 0.0;
}

}  // namespace fizzy
