#include "dynamics/lanes.hpp"

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "dynamics/hybrid_ball.hpp"
#include "dynamics/lanes_soa.hpp"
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

namespace {
// One kernel call on n <= kLaneWidth states whose lane constants are already gathered
// (c[i], packable: AVX2 and no braked motor among them). Unused lanes repeat lane 0.
void rhs_batch(int n, const kernel::Consts<double>* const* c, const Model* const* models,
               const StateVector* const* x, const double* u, StateVector* const* x_dot,
               ContactForce* const* cf) {
  const double* cp[kLaneWidth];
  const double* xp[kLaneWidth];
  double uc[kLaneWidth];
  double* xdp[kLaneWidth];
  StateVector spare[kLaneWidth];
  bool any_cf = false;
  for (int i = 0; i < kLaneWidth; ++i) {
    const int j = i < n ? i : 0;
    cp[i] = reinterpret_cast<const double*>(c[j]);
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
}  // namespace

void state_derivative_lanes(int n, const Model* const* models, const StateVector* const* x,
                            const double* u, StateVector* const* x_dot,
                            ContactForce* const* cf) {
  bool packable = use_avx2() && n > 1;
  for (int i = 0; i < n && packable; ++i) packable = !models[i]->design().motor_locked;
  if (!packable) {
    for (int i = 0; i < n; ++i) state_derivative(*models[i], *x[i], u[i], *x_dot[i], cf[i]);
    return;
  }
  kernel::Consts<double> c[kLaneWidth];
  const kernel::Consts<double>* cp[kLaneWidth];
  for (int i = 0; i < n; ++i) {
    c[i] = kernel::constants_of(*models[i]);
    cp[i] = &c[i];
  }
  rhs_batch(n, cp, models, x, u, x_dot, cf);
}

namespace {
// Either integrator type (the same protocol: pending_stage, feed_stage, model, control).
template <class In>
void run_lanes_of(std::span<In* const> lanes) {
  // The lanes' constants are gathered once per call (one tick), not at every stage, and
  // the work lists live on the thread: a tick allocates nothing.
  struct Lane {
    In* in;
    const Model* model;
    bool packable;
    kernel::Consts<double> c;
  };
  // A lane with a stage pending: its state and whether the contact force is wanted there.
  struct Pending {
    const Lane* lane;
    const StateVector* x;
    bool with_contact;
  };
  thread_local std::vector<Lane> all;
  thread_local std::vector<Pending> next;
  all.clear();
  const bool avx2 = use_avx2();
  for (In* in : lanes) {
    const Model& m = in->model();
    all.push_back({in, &m, avx2 && !m.design().motor_locked, kernel::constants_of(m)});
  }
  StateVector k[kLaneWidth];
  ContactForce cfs[kLaneWidth];
  for (;;) {
    // Feeding one lane's stage does not touch another's, so the pending stages of a round
    // are collected once, before any is fed.
    next.clear();
    for (const Lane& l : all) {
      bool with_contact = false;
      if (const StateVector* x = l.in->pending_stage(&with_contact)) next.push_back({&l, x, with_contact});
    }
    if (next.empty()) return;
    for (std::size_t b = 0; b < next.size(); b += kLaneWidth) {
      const int n = static_cast<int>(std::min<std::size_t>(kLaneWidth, next.size() - b));
      const Model* models[kLaneWidth];
      const kernel::Consts<double>* cp[kLaneWidth];
      const StateVector* xs[kLaneWidth];
      double u[kLaneWidth];
      StateVector* kd[kLaneWidth];
      ContactForce* cf[kLaneWidth];
      bool packable = n > 1;
      for (int i = 0; i < n; ++i) {
        const Pending& p = next[b + i];
        xs[i] = p.x;
        models[i] = p.lane->model;
        cp[i] = &p.lane->c;
        u[i] = p.lane->in->control();
        kd[i] = &k[i];
        cf[i] = p.with_contact ? &cfs[i] : nullptr;
        packable = packable && p.lane->packable;
      }
      if (packable) {
        rhs_batch(n, cp, models, xs, u, kd, cf);
      } else {
        for (int i = 0; i < n; ++i) state_derivative(*models[i], *xs[i], u[i], *kd[i], cf[i]);
      }
      for (int i = 0; i < n; ++i) next[b + i].lane->in->feed_stage(k[i], cf[i]);
    }
  }
}

// Up to kLaneWidth unbraked integrators with an advance in progress, whole RK4 steps at a
// time in structure-of-arrays form (detail::Rk4Soa): the four stages, the combination and
// the normalization in AVX2, then each lane's step end (contact record, stop event, time)
// in its own integrator. A lane whose advance ends drops out of the steps; unused lanes
// repeat lane 0 and are never stepped.
void run_soa_group(Integrator* const* group, int n) {
  detail::Rk4Soa s;
  bool want_force = false;
  for (int i = 0; i < kLaneWidth; ++i) {
    const Integrator& in = *group[i < n ? i : 0];
    const kernel::Consts<double> c = kernel::constants_of(in.model());
    const double* cd = reinterpret_cast<const double*>(&c);
    for (int j = 0; j < 16; ++j) s.c[j][i] = cd[j];
    s.uc[i] = std::clamp(in.control(), -1.0, 1.0);
    s.h[i] = in.rk4_step_size();
    for (int j = 0; j < 11; ++j) s.x[j][i] = in.state()[j];
    if (i < n) want_force = want_force || in.options().monitor_contact;
  }
  s.live = (1 << n) - 1;
  StateVector x_new;
  while (s.live != 0) {
    detail::rk4_step_lanes_avx2(s, want_force);
    for (int i = 0; i < n; ++i) {
      if (!(s.live & (1 << i))) continue;
      Integrator& in = *group[i];
      if (in.options().monitor_contact) {
        in.stage_contact(contact_from_force(in.model(), Vec3(s.F[0][i], s.F[1][i], s.F[2][i])));
      }
      for (int j = 0; j < 11; ++j) x_new[j] = s.x[j][i];
      if (!in.end_step(x_new, &s.k1[0][i], kLaneWidth)) s.live &= ~(1 << i);
    }
  }
}
}  // namespace

void run_lanes(std::span<Integrator* const> lanes) {
  if (!use_avx2()) {
    run_lanes_of(lanes);
    return;
  }
  // Braked motors take the kernel's other solve: they run through the stage protocol.
  thread_local std::vector<Integrator*> braked;
  braked.clear();
  Integrator* group[kLaneWidth];
  int n = 0;
  for (Integrator* in : lanes) {
    if (!in->rk4_active()) continue;
    if (in->model().design().motor_locked) {
      braked.push_back(in);
      continue;
    }
    group[n++] = in;
    if (n == kLaneWidth) {
      run_soa_group(group, n);
      n = 0;
    }
  }
  if (n > 0) run_soa_group(group, n);
  if (!braked.empty()) run_lanes_of(std::span<Integrator* const>(braked));
}
void run_lanes(std::span<HybridIntegrator* const> lanes) { run_lanes_of(lanes); }

}  // namespace fizzy
