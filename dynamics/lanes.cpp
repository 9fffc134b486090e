#include "dynamics/lanes.hpp"

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <type_traits>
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
                    double* const* x_dot, double* F, double* pivot = nullptr);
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
               ContactForce* const* cf, double* pivots = nullptr) {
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
  alignas(32) double pv[kLaneWidth];
  detail::rhs_lanes_avx2(cp, xp, uc, xdp, any_cf ? F : nullptr, pivots ? pv : nullptr);
  if (pivots) std::copy(pv, pv + n, pivots);
  if (!any_cf) return;
  for (int i = 0; i < n; ++i) {
    if (cf[i]) *cf[i] = contact_from_force(*models[i], Vec3(F[3 * i], F[3 * i + 1], F[3 * i + 2]));
  }
}
}  // namespace

namespace {
// The kernel packs these states (AVX2, more than one, no braked motor: a braked motor takes
// the kernel's other solve); else the scalar path, one state at a time.
bool kernel_packs(int n, const Model* const* models) {
  bool p = use_avx2() && n > 1;
  for (int i = 0; i < n && p; ++i) p = !models[i]->design().motor_locked;
  return p;
}
}  // namespace

bool state_derivative_lanes(int n, const Model* const* models, const StateVector* const* x,
                            const double* u, StateVector* const* x_dot,
                            ContactForce* const* cf, double* pivots) {
  if (!kernel_packs(n, models)) {
    for (int i = 0; i < n; ++i) state_derivative(*models[i], *x[i], u[i], *x_dot[i], cf[i]);
    return false;
  }
  kernel::Consts<double> c[kLaneWidth];
  const kernel::Consts<double>* cp[kLaneWidth];
  for (int i = 0; i < n; ++i) {
    c[i] = kernel::constants_of(*models[i]);
    cp[i] = &c[i];
  }
  rhs_batch(n, cp, models, x, u, x_dot, cf, pivots);
  return true;
}

namespace {
// Lane i of a structure-of-arrays pack (lanes_soa.hpp: each holds c[16][4] and uc[4]): the
// model's kernel constants, field by field, and the clipped command.
template <class Soa>
void load_lane_inputs(Soa& s, int i, const Model& m, double u) {
  static_assert(sizeof(kernel::Consts<double>) == sizeof(s.c) / kLaneWidth);
  const kernel::Consts<double> c = kernel::constants_of(m);
  const double* cd = reinterpret_cast<const double*>(&c);
  for (int j = 0; j < 16; ++j) s.c[j][i] = cd[j];
  s.uc[i] = std::clamp(u, -1.0, 1.0);
}
}  // namespace

void imu_lanes(int n, const Model* const* models, const StateVector* const* x, const double* u,
               ImuReading* const* out) {
  if (!kernel_packs(n, models)) {
    for (int i = 0; i < n; ++i) *out[i] = imu(*models[i], *x[i], u[i]);
    return;
  }
  detail::BlockAccelerationSoa s;
  for (int i = 0; i < kLaneWidth; ++i) {
    const int l = i < n ? i : 0;  // unused lanes repeat lane 0
    load_lane_inputs(s, i, *models[l], u[l]);
    for (int j = 0; j < 11; ++j) s.x[j][i] = (*x[l])[j];
  }
  s.live = (1 << n) - 1;
  detail::block_acceleration_lanes_avx2(s);
  for (int i = 0; i < n; ++i) {
    *out[i] = imu_from_block_acceleration(*models[i], *x[i], Vec3(s.e1[0][i], s.e1[1][i], s.e1[2][i]),
                                          Vec3(s.a_P[0][i], s.a_P[1][i], s.a_P[2][i]));
  }
}

namespace {
// Either integrator type (the same protocol: pending_stage, feed_stage, model, control).
// With settle (hybrid only), a lane drops out as soon as a rolling step has begun on it
// (HybridIntegrator::rk4_step_begun), for the structure-of-arrays steps to take over.
template <class In>
void run_lanes_of(std::span<In* const> lanes, bool settle = false) {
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
      if constexpr (std::is_same_v<In, HybridIntegrator>) {
        if (settle && l.in->rk4_step_begun()) continue;
      }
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
// repeat lane 0 and are never stepped. An advance's steps are sized from its first
// stage's LDL^T pivot (the stiffness screen's, at the same state), so that stage is taken
// alone first and the screen assembles no mass matrix of its own.
void run_soa_group(Integrator* const* group, int n) {
  detail::Rk4Soa s;
  bool want_force = false, unsized = false;
  for (int i = 0; i < kLaneWidth; ++i) {
    const Integrator& in = *group[i < n ? i : 0];
    load_lane_inputs(s, i, in.model(), in.control());
    s.h[i] = in.rk4_step_size();
    for (int j = 0; j < 11; ++j) s.x[j][i] = in.state()[j];
    if (i < n) {
      want_force = want_force || in.options().monitor_contact;
      unsized = unsized || !in.rk4_steps_sized();
    }
  }
  s.live = (1 << n) - 1;
  if (unsized) {
    detail::rk4_first_stage_lanes_avx2(s, want_force);
    for (int i = 0; i < n; ++i) {
      Integrator& in = *group[i];
      if (!in.rk4_steps_sized()) in.size_steps_from_pivot(s.d3[i]);
      s.h[i] = in.rk4_step_size();
    }
  }
  StateVector x_new;
  bool k1_given = unsized;
  while (s.live != 0) {
    detail::rk4_step_lanes_avx2(s, want_force, k1_given);
    k1_given = false;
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
namespace {
// The lane's step start, first stage and step size into column i.
void load_hybrid_lane(detail::HybridRk4Soa& s, int i, const HybridIntegrator& hy) {
  const HybridVector& x = hy.hybrid_state();
  const HybridVector& k1 = hy.rk4_first_stage();
  for (int j = 0; j < HybridIntegrator::kLaneEntries; ++j) {
    s.x[j][i] = x[HybridIntegrator::kLaneIndex[j]];
    s.k1[j][i] = k1[HybridIntegrator::kLaneIndex[j]];
  }
  s.h[i] = hy.rk4_step_size();
}

// Up to kLaneWidth unbraked hybrid integrators, each with a rolling step begun, whole RK4
// steps at a time in structure-of-arrays form (detail::HybridRk4Soa). Each step's end goes
// to its own integrator (end_lane_step: events, transitions, the sliding and flight phases
// on the scalar path); where that is not simply the next step of the span, the lane's
// stages are fed one by one (the scalar kernel, as advance() does) until its next rolling
// step has begun, which is loaded again, or its advance is over.
void run_hybrid_soa_group(HybridIntegrator* const* group, int n) {
  static_assert(HybridIntegrator::kLaneStride == kLaneWidth);  // end_lane_step's columns
  detail::HybridRk4Soa s;
  for (int i = 0; i < kLaneWidth; ++i) {
    const HybridIntegrator& hy = *group[i < n ? i : 0];
    load_lane_inputs(s, i, hy.model(), hy.control());
    load_hybrid_lane(s, i, hy);
  }
  s.live = (1 << n) - 1;
  StateVector k;
  ContactForce cf;
  while (s.live != 0) {
    detail::hybrid_rk4_step_lanes_avx2(s);
    for (int i = 0; i < n; ++i) {
      if (!(s.live & (1 << i))) continue;
      HybridIntegrator& hy = *group[i];
      if (hy.end_lane_step(&s.x[0][i], &s.k1[0][i], s.tau[i],
                           Vec3(s.F[0][i], s.F[1][i], s.F[2][i]), s.zero[i] == 0.0)) {
        continue;
      }
      bool with_contact = false;
      while (!hy.rk4_step_begun()) {
        const StateVector* xs = hy.pending_stage(&with_contact);
        if (!xs) break;
        state_derivative(hy.model(), *xs, hy.control(), k, with_contact ? &cf : nullptr);
        hy.feed_stage(k, with_contact ? &cf : nullptr);
      }
      if (hy.rk4_step_begun()) {
        load_hybrid_lane(s, i, hy);
      } else {
        s.live &= ~(1 << i);
      }
    }
  }
}
}  // namespace

void begin_lanes(std::span<HybridIntegrator* const> lanes, std::span<const double> t_target,
                 std::span<const StopFunction* const> stop) {
  if (use_avx2()) {
    // A restart normalizes the quaternion and checks the rolling contact force there
    // (resolve_mode); the span's first stage is at that state too unless the second
    // normalization (sync) moves a bit. Both are offered from one batched evaluation.
    const Model* models[kLaneWidth];
    StateVector xs[kLaneWidth], kd[kLaneWidth];
    ContactForce cfs[kLaneWidth];
    double u[kLaneWidth];
    HybridIntegrator* who[kLaneWidth];
    int n = 0;
    auto flush = [&] {
      const StateVector* xp[kLaneWidth];
      StateVector* kp[kLaneWidth];
      ContactForce* cp[kLaneWidth];
      for (int i = 0; i < n; ++i) {
        xp[i] = &xs[i];
        kp[i] = &kd[i];
        cp[i] = &cfs[i];
      }
      double pivots[kLaneWidth];
      const bool has_pivots = state_derivative_lanes(n, models, xp, u, kp, cp, pivots);
      for (int i = 0; i < n; ++i) {
        who[i]->offer_rolling_stage(xs[i], u[i], kd[i], cfs[i], has_pivots, has_pivots ? pivots[i] : 0.0);
      }
      n = 0;
    };
    for (HybridIntegrator* hy : lanes) {
      if (hy->mode() != ContactMode::kRolling || hy->model().design().motor_locked) continue;
      xs[n] = hy->hybrid_state().head<11>();
      xs[n].segment<4>(kQw).normalize();  // as check_target_and_restart normalizes it
      models[n] = &hy->model();
      u[n] = hy->control();
      who[n] = hy;
      if (++n == kLaneWidth) flush();
    }
    if (n > 0) flush();
  }
  for (std::size_t i = 0; i < lanes.size(); ++i) lanes[i]->begin_advance(t_target[i], stop[i]);
}

void run_lanes(std::span<HybridIntegrator* const> lanes) {
  if (!use_avx2()) {
    run_lanes_of(lanes);
    return;
  }
  // Braked motors take the kernel's other solve: they run through the stage protocol.
  thread_local std::vector<HybridIntegrator*> braked, open;
  braked.clear();
  open.clear();
  for (HybridIntegrator* hy : lanes) {
    (hy->model().design().motor_locked ? braked : open).push_back(hy);
  }
  // The stages before a rolling step begins (a span's stage 0: the tick's start) batched
  // through the stage protocol, then the steps in structure-of-arrays groups.
  run_lanes_of(std::span<HybridIntegrator* const>(open), true);
  HybridIntegrator* group[kLaneWidth];
  int n = 0;
  for (HybridIntegrator* hy : open) {
    if (!hy->rk4_step_begun()) continue;
    group[n++] = hy;
    if (n == kLaneWidth) {
      run_hybrid_soa_group(group, n);
      n = 0;
    }
  }
  if (n > 0) run_hybrid_soa_group(group, n);
  if (!braked.empty()) run_lanes_of(std::span<HybridIntegrator* const>(braked));
}

}  // namespace fizzy
