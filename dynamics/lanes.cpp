#include "dynamics/lanes.hpp"

#include <algorithm>
#include <cstdlib>
#include <cstring>

#include "dynamics/rhs_kernel.hpp"

namespace fizzy {

namespace detail {
// lanes_avx2.cpp (compiled with -mavx2): four lanes, unbraked motors. consts[i] points to
// lane i's kernel::Consts<double> as 16 doubles in declaration order; uc are the clipped
// commands; F (12 doubles, or null) receives the contact forces.
void rhs_lanes_avx2(const double* const* consts, const double* const* x, const double* uc,
                    double* const* x_dot, double* F);
}  // namespace detail

namespace {
bool use_avx2() {
  static const bool yes = [] {
    const char* env = std::getenv("FIZZY_LANES");
    if (env && std::strcmp(env, "scalar") == 0) return false;
#if defined(__x86_64__) || defined(__i386__)
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") != 0;
#else
    return false;
#endif
  }();
  return yes;
}
static_assert(sizeof(kernel::Consts<double>) == 16 * sizeof(double));
}  // namespace

const char* lane_kernel() { return use_avx2() ? "avx2" : "scalar"; }

void state_derivative_lanes(int n, const Model* const* models, const StateVector* const* x,
                            const double* u, StateVector* const* x_dot,
                            ContactForce* const* cf) {
  bool packable = use_avx2() && n > 1;
  for (int i = 0; i < n && packable; ++i) packable = !models[i]->design().motor_locked;
  if (!packable) {
    for (int i = 0; i < n; ++i) state_derivative(*models[i], *x[i], u[i], *x_dot[i], cf[i]);
    return;
  }
  // Unused lanes repeat lane 0 (their results are dropped).
  kernel::Consts<double> c[kLaneWidth];
  const double* cp[kLaneWidth];
  const double* xp[kLaneWidth];
  double uc[kLaneWidth];
  double* xdp[kLaneWidth];
  StateVector spare[kLaneWidth];
  bool any_cf = false;
  for (int i = 0; i < kLaneWidth; ++i) {
    const int j = i < n ? i : 0;
    c[i] = kernel::constants_of(*models[j]);
    cp[i] = reinterpret_cast<const double*>(&c[i]);
    xp[i] = x[j]->data();
    uc[i] = std::clamp(u[j], -1.0, 1.0);
    xdp[i] = i < n ? x_dot[i]->data() : spare[i].data();
    if (i < n && cf[i]) any_cf = true;
  }
  double F[3 * kLaneWidth];
  detail::rhs_lanes_avx2(cp, xp, uc, xdp, any_cf ? F : nullptr);
  if (!any_cf) return;
  for (int i = 0; i < n; ++i) {
    if (cf[i]) *cf[i] = contact_from_force(*models[i], Vec3(F[3 * i], F[3 * i + 1], F[3 * i + 2]));
  }
}

void run_lanes(std::span<Integrator* const> lanes) {
  std::vector<Integrator*> live(lanes.begin(), lanes.end());
  std::vector<Integrator*> next;
  StateVector k[kLaneWidth];
  ContactForce cfs[kLaneWidth];
  for (;;) {
    next.clear();
    for (Integrator* in : live) {
      if (in->pending_stage()) next.push_back(in);
    }
    if (next.empty()) return;
    for (std::size_t b = 0; b < next.size(); b += kLaneWidth) {
      const int n = static_cast<int>(std::min<std::size_t>(kLaneWidth, next.size() - b));
      const Model* models[kLaneWidth];
      const StateVector* xs[kLaneWidth];
      double u[kLaneWidth];
      StateVector* kd[kLaneWidth];
      ContactForce* cf[kLaneWidth];
      for (int i = 0; i < n; ++i) {
        Integrator& in = *next[b + i];
        bool with_contact = false;
        xs[i] = in.pending_stage(&with_contact);
        models[i] = &in.model();
        u[i] = in.control();
        kd[i] = &k[i];
        cf[i] = with_contact ? &cfs[i] : nullptr;
      }
      state_derivative_lanes(n, models, xs, u, kd, cf);
      for (int i = 0; i < n; ++i) next[b + i]->feed_stage(k[i], cf[i]);
    }
    live.swap(next);
  }
}

}  // namespace fizzy
