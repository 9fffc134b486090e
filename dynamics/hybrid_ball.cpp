#include "dynamics/hybrid_ball.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>
#include <stdexcept>

#include <Eigen/Cholesky>
#include <Eigen/LU>

#include "common/error.hpp"
#include "dynamics/cvode_handle.hpp"
#include "dynamics/small_llt.hpp"

namespace fizzy {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

inline Mat3 skew(const Vec3& v) {
  Mat3 S;
  S << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return S;
}

inline StateVector head11(const HybridVector& x) { return x.head<11>(); }

// J nu = v_O + R e_z x w  (H3); e_z x w = (-w_y, w_x, 0).
inline Vec3 apply_J(double R, const Vec7& nu) {
  return Vec3(nu[0] - R * nu[4], nu[1] + R * nu[3], nu[2]);
}

// The factorization of M_f every free-body solve uses: the hand-written one of
// dynamics/small_llt.hpp (Eigen's LLT bits at a fraction of the cost), Eigen's own where M_f
// is not positive definite (no physical design), so that such a case fails as before.
class FreeBodyFactor {
 public:
  explicit FreeBodyFactor(const Mat7& M) : fast_(hand_.compute(M)) {
    if (!fast_) eigen_.compute(M);
  }
  Vec7 solve(const Vec7& f) const {
    if (!fast_) return eigen_.solve(f);
    Vec7 x;
    hand_.solve(f, x);
    return x;
  }
  Mat73 solve(const Mat73& B) const {
    if (!fast_) return eigen_.solve(B);
    Mat73 X;
    hand_.solve(B, X);
    return X;
  }

 private:
  Llt7 hand_;
  bool fast_;
  Eigen::LLT<Mat7> eigen_;
};

// M_f^-1 J^T, and G = J M_f^-1 J^T, from a factorization of M_f.
template <class Factor>
inline void delassus(const Factor& llt, double R, Mat73& W, Mat3& G) {
  Mat73 JT = Mat73::Zero();
  JT.topRows<3>().setIdentity();
  // (R [e_z]x)^T = -R [e_z]x : rows 3-5 map F to the moment (-R e_z) x F about O.
  JT.middleRows<3>(3) = -R * skew(Vec3::UnitZ());
  W = llt.solve(JT);
  for (int j = 0; j < 3; ++j) G.col(j) = apply_J(R, W.col(j));
  G = 0.5 * (G + G.transpose());  // symmetric by construction; remove rounding asymmetry
}

// (H1), (H2) without the motor torque and without the brake modification.
void assemble_free(const Model& m, const Kinematics& k, Mat7& M, Vec7& f) {
  const Design& d = m.design();
  const double ma = d.m_a, mb = d.m_b, Iax = m.axle_inertia();
  const Vec3& pA = k.p_OA;
  const Vec3& pP = k.p_OP;
  const Vec3& t = k.t;
  const Vec3 s = ma * pA + mb * pP;  // first moment of the off-centre masses about O
  M.setZero();
  M.topLeftCorner<3, 3>() = m.m_total() * Mat3::Identity();
  M.block<3, 3>(0, 3) = -skew(s);  // sum m_i (-[p_i]x)
  M.block<3, 3>(3, 0) = skew(s);
  M.block<3, 1>(0, 6) = mb * t;
  M.block<1, 3>(6, 0) = mb * t.transpose();
  const Mat3 I = Mat3::Identity();
  M.block<3, 3>(3, 3) = m.shell_inertia() * I + Iax * (I - k.e1 * k.e1.transpose()) +
                        ma * (pA.squaredNorm() * I - pA * pA.transpose()) +
                        mb * (pP.squaredNorm() * I - pP * pP.transpose());
  const Vec3 Mwp = mb * pP.cross(t);
  M.block<3, 1>(3, 6) = Mwp;
  M.block<1, 3>(6, 3) = Mwp.transpose();
  M(6, 6) = mb * d.r * d.r;
  // Velocity products (D4) plus gravity: g e_z + beta_i.
  const Vec3& w = k.w;
  const double ww = w.squaredNorm();
  Vec3 gA = w * w.dot(pA) - ww * pA;
  Vec3 gP = w * w.dot(pP) - ww * pP + (2.0 * k.phidot) * w.cross(t) - (k.phidot * k.phidot) * k.rho;
  gA.z() += d.g;
  gP.z() += d.g;
  f.head<3>() = -ma * gA - mb * gP;
  f.z() -= d.m_s * d.g;
  f.segment<3>(3) = -ma * pA.cross(gA) - mb * pP.cross(gP) + (Iax * k.e1.dot(w)) * w.cross(k.e1);
  f[6] = -mb * t.dot(gP);
}

// Motor torque (or, braked, the brake row), applied to (M, f).
double apply_motor(const Model& m, double u, double phidot, Mat7& M, Vec7& f) {
  if (m.design().motor_locked) {
    // phi_ddot = 0: row and column 7 become the unit vector, so the first six rows are the
    // rigid ball's equations and the brake supplies whatever torque they need.
    M.row(6).setZero();
    M.col(6).setZero();
    M(6, 6) = 1.0;
    f[6] = 0.0;
    return 0.0;
  }
  const double tau = motor_torque(m, u, phidot);
  f[6] += tau;
  return tau;
}

inline Vec7 speeds_of(const HybridVector& x) {
  Vec7 nu;
  nu << x[kVx], x[kVy], x[kVz], x[kWx], x[kWy], x[kWz], x[kPhidot];
  return nu;
}

inline void kinematic_rates(const HybridVector& x, HybridVector& xd) {
  const double qw = x[kQw], qx = x[kQx], qy = x[kQy], qz = x[kQz];
  const double wx = x[kWx], wy = x[kWy], wz = x[kWz];
  xd[kQw] = 0.5 * (-wx * qx - wy * qy - wz * qz);
  xd[kQx] = 0.5 * (wx * qw + wy * qz - wz * qy);
  xd[kQy] = 0.5 * (-wx * qz + wy * qw + wz * qx);
  xd[kQz] = 0.5 * (wx * qy - wy * qx + wz * qw);
  xd[kPhi] = x[kPhidot];
}

// The hybrid derivative in rolling mode from the reduced one xd11 = state_derivative(x11)
// (and its contact force cf where the caller wants the contact quantities): the same for
// the scalar path and the lanes.
void rolling_extension(const Model& m, double u, const StateVector& x11, const StateVector& xd11,
                       const ContactForce* cf, const Vec2& slip_hint, HybridVector& xd,
                       HybridContact* c) {
  const Design& d = m.design();
  const double R = d.R;
  xd.setZero();
  xd.head<11>() = xd11;
  xd[kVx] = R * xd11[kWy];  // a_O = w_dot x R e_z
  xd[kVy] = -R * xd11[kWx];
  const double tau = d.motor_locked ? 0.0 : motor_torque(m, u, x11[kPhidot]);
  xd[kWorkMotor] = tau * x11[kPhidot];
  if (c) {
    c->F_C = cf->F_C;
    c->normal = cf->normal;
    c->tangential = cf->tangential;
    c->friction_ratio = cf->friction_ratio;
    c->slip.setZero();
    c->slip_dir = slip_hint;
    c->painleve_denominator = 1.0;
    c->tau = tau;
  }
}

}  // namespace

HybridVector hybrid_from_rolling(const Model& m, const StateVector& x) {
  HybridVector h = HybridVector::Zero();
  h.head<11>() = x;
  const double R = m.design().R;
  h[kZ] = R;
  h[kVx] = R * x[kWy];  // v_O = w x R e_z
  h[kVy] = -R * x[kWx];
  h[kVz] = 0.0;
  return h;
}

Vec7 free_speeds(const HybridVector& x) { return speeds_of(x); }

void free_mass_matrix_and_force(const Model& m, const HybridVector& x, double u, Mat7& M,
                                Vec7& f, double* tau) {
  const Kinematics k = kinematics(m, head11(x));
  assemble_free(m, k, M, f);
  const double t = apply_motor(m, u, x[kPhidot], M, f);
  if (tau) *tau = t;
}

Eigen::Matrix<double, 3, 7> contact_jacobian(const Model& m) {
  Eigen::Matrix<double, 3, 7> J = Eigen::Matrix<double, 3, 7>::Zero();
  J.leftCols<3>().setIdentity();
  J.block<3, 3>(0, 3) = m.design().R * skew(Vec3::UnitZ());
  return J;
}

Vec3 slip_velocity(const Model& m, const HybridVector& x) {
  return apply_J(m.design().R, speeds_of(x));
}

namespace {

// T = ½ νᵀ M ν and V = g (m z + m_a z_A + m_b z_P) at a pose whose kinematics are known
// (one kinematics() per energy instead of one per term).
double kinetic_energy_at(const Model& m, const Kinematics& k, const HybridVector& x) {
  Mat7 M;
  Vec7 f;
  assemble_free(m, k, M, f);
  const Vec7 nu = speeds_of(x);
  return 0.5 * nu.dot(M * nu);
}

double potential_energy_at(const Model& m, const Kinematics& k, const HybridVector& x) {
  const Design& d = m.design();
  return d.g * (m.m_total() * x[kZ] + d.m_a * k.p_OA.z() + d.m_b * k.p_OP.z());
}

}  // namespace

double hybrid_kinetic_energy(const Model& m, const HybridVector& x) {
  return kinetic_energy_at(m, kinematics(m, head11(x)), x);
}

double hybrid_energy(const Model& m, const HybridVector& x) {
  const Kinematics k = kinematics(m, head11(x));
  return kinetic_energy_at(m, k, x) + potential_energy_at(m, k, x);
}

Vec3 hybrid_com(const Model& m, const HybridVector& x) {
  const Design& d = m.design();
  const Kinematics k = kinematics(m, head11(x));
  return Vec3(x[kX], x[kY], x[kZ]) + (d.m_a * k.p_OA + d.m_b * k.p_OP) / m.m_total();
}

Vec3 hybrid_com_velocity(const Model& m, const HybridVector& x) {
  const Design& d = m.design();
  const Kinematics k = kinematics(m, head11(x));
  const Vec3 v_O(x[kVx], x[kVy], x[kVz]);
  return v_O + (d.m_a * k.w.cross(k.p_OA) + d.m_b * (k.w.cross(k.p_OP) + k.phidot * k.t)) /
                   m.m_total();
}

Vec3 hybrid_angular_momentum_about_com(const Model& m, const HybridVector& x) {
  const Design& d = m.design();
  const Kinematics k = kinematics(m, head11(x));
  const Vec3 v_O(x[kVx], x[kVy], x[kVz]);
  const Vec3 p_OG = (d.m_a * k.p_OA + d.m_b * k.p_OP) / m.m_total();
  const Vec3 v_A = v_O + k.w.cross(k.p_OA);
  const Vec3 v_P = v_O + k.w.cross(k.p_OP) + k.phidot * k.t;
  const Vec3 I_w = m.shell_inertia() * k.w + m.axle_inertia() * (k.w - k.e1 * k.e1.dot(k.w));
  return d.m_s * (-p_OG).cross(v_O) + d.m_a * (k.p_OA - p_OG).cross(v_A) +
         d.m_b * (k.p_OP - p_OG).cross(v_P) + I_w;
}

bool friction_circle_direction(const Mat3& G, const Vec3& b, double mu, const Vec2& guess,
                               FrictionDirection& out) {
  const double Gzz = G(2, 2);
  Vec2 g0 = guess.norm() > 0 ? Vec2(guess.normalized()) : Vec2::UnitX();
  if (mu == 0.0) {  // frictionless: n = e_z, every direction is consistent
    out.d = g0;
    out.denominator = 1.0;
    out.N = -b.z() / Gzz;
    return out.N >= 0.0;
  }
  struct Eval {
    double h, lam, D, N;
  };
  // xi_t(theta) x d(theta) = 0 with xi_t . d >= 0, N >= 0 and (G n)_z > 0.
  auto eval_dir = [&](const Vec2& d) {
    const Vec3 n(-mu * d.x(), -mu * d.y(), 1.0);
    const Vec3 Gn = G * n;
    Eval e;
    e.D = Gn.z() / Gzz;
    e.N = -b.z() / Gn.z();
    const Vec2 xi = b.head<2>() + e.N * Gn.head<2>();
    e.h = xi.x() * d.y() - xi.y() * d.x();
    e.lam = xi.dot(d);
    return e;
  };
  auto eval = [&](double th) { return eval_dir(Vec2(std::cos(th), std::sin(th))); };
  constexpr int kScan = 144;
  const double two_pi = 2.0 * std::numbers::pi;
  // The scan's directions (cos, sin of two_pi i / kScan), the same for every call: taken
  // once, by the same libm calls.
  static const std::array<Vec2, kScan + 1> scan_dir = [&] {
    std::array<Vec2, kScan + 1> a;
    for (int i = 0; i <= kScan; ++i) {
      const double th = two_pi * i / kScan;
      a[i] = Vec2(std::cos(th), std::sin(th));
    }
    return a;
  }();
  bool found = false;
  double best_score = kInf;
  Eval prev = eval_dir(scan_dir[0]);
  for (int i = 1; i <= kScan; ++i) {
    const double th0 = two_pi * (i - 1) / kScan, th1 = two_pi * i / kScan;
    const Eval cur = eval_dir(scan_dir[i]);
    if (prev.D > 0 && cur.D > 0 && (prev.h <= 0) != (cur.h <= 0)) {
      double lo = th0, hi = th1;
      const bool lo_neg = prev.h <= 0;
      for (int it = 0; it < 60; ++it) {
        const double mid = 0.5 * (lo + hi);
        ((eval(mid).h <= 0) == lo_neg ? lo : hi) = mid;
      }
      const double th = 0.5 * (lo + hi);
      const Eval e = eval(th);
      const Vec2 d(std::cos(th), std::sin(th));
      if (e.D > 0 && e.N >= 0 && e.lam >= -1e-12 * (b.norm() + 1e-300)) {
        const double score = (d - g0).squaredNorm();
        if (score < best_score) {
          best_score = score;
          out.d = d;
          out.N = e.N;
          out.denominator = e.D;
          found = true;
        }
      }
    }
    prev = cur;
  }
  return found;
}

// P(h) = -G^-1 (v_C + h b) = stop_impulse + h rolling_force; both in the cone (n = e_z).
bool stick_within(const HybridContact& c, double h, double mu) {
  const Vec3& F = c.rolling_force;
  const Vec3 P = c.stop_impulse + h * F;
  return F.z() > 0.0 && F.head<2>().norm() < mu * F.z() && P.z() > 0.0 &&
         P.head<2>().norm() <= mu * P.z();
}

void hybrid_derivative(const Model& m, const HybridVector& x, double u, ContactMode mode,
                       const Vec2& slip_hint, HybridVector& xd, HybridContact* c,
                       double dir_speed, bool stick_terms) {
  const Design& d = m.design();
  const double R = d.R;
  if (mode == ContactMode::kRolling) {
    // The reduced model itself: hybrid rolling is the rolling model, bit for bit.
    StateVector x11 = x.head<11>(), xd11;
    ContactForce cf;
    // The contact force only where the caller reads it (step ends, events): RK4's inner
    // stages skip it, as the rolling integrator's do.
    state_derivative(m, x11, u, xd11, c ? &cf : nullptr);
    rolling_extension(m, u, x11, xd11, c ? &cf : nullptr, slip_hint, xd, c);
    return;
  }
  xd.setZero();
  const Kinematics k = kinematics(m, head11(x));
  Mat7 M;
  Vec7 f;
  assemble_free(m, k, M, f);
  const double tau = apply_motor(m, u, x[kPhidot], M, f);
  const FreeBodyFactor llt(M);
  Vec7 nudot = llt.solve(f);
  HybridContact info;
  info.tau = tau;
  info.friction_ratio = kInf;
  if (mode == ContactMode::kSliding) {
    Mat73 W;
    Mat3 G;
    delassus(llt, R, W, G);
    const Vec3 b = apply_J(R, nudot);  // free slip acceleration
    Vec3 s = apply_J(R, speeds_of(x));
    s.z() = 0.0;
    const double speed = s.head<2>().norm();
    const Vec2 dir = speed > dir_speed ? Vec2(s.head<2>() / speed) : slip_hint;
    const Vec3 n(-d.mu * dir.x(), -d.mu * dir.y(), 1.0);
    const Vec3 Gn = G * n;
    // (H4): v_z' = b_z + N (G n)_z = 0.
    const double N = -b.z() / Gn.z();
    nudot += W * (N * n);
    info.F_C = N * n;
    info.normal = N;
    info.tangential = d.mu * std::abs(N);
    info.friction_ratio = N > 0 ? 1.0 : kInf;
    info.slip = s;
    info.slip_dir = dir;
    info.painleve_denominator = Gn.z() / G(2, 2);
    if (c && stick_terms) {
      const Mat3 Gi = G.inverse();
      info.stop_impulse = -(Gi * s);
      info.rolling_force = -(Gi * b);
    }
    xd[kWorkLost] = d.mu * N * speed;  // -F . v_C = mu N |v_C|
    nudot[2] = 0.0;                    // the height constraint, exactly
  } else {
    info.slip = apply_J(R, speeds_of(x));
    info.slip_dir = slip_hint;
  }
  xd[kX] = x[kVx];
  xd[kY] = x[kVy];
  kinematic_rates(x, xd);
  xd.segment<3>(kWx) = nudot.segment<3>(3);
  xd[kPhidot] = d.motor_locked ? 0.0 : nudot[6];
  xd[kZ] = mode == ContactMode::kFlight ? x[kVz] : 0.0;
  xd.segment<3>(kVx) = nudot.head<3>();
  xd[kWorkMotor] = tau * x[kPhidot];
  if (c) *c = info;
}

ImpactResult apply_impact(const Model& m, HybridVector& x, double e) {
  const Design& d = m.design();
  const double R = d.R;
  const Kinematics k = kinematics(m, head11(x));
  Mat7 M;
  Vec7 f;
  assemble_free(m, k, M, f);
  apply_motor(m, 0.0, x[kPhidot], M, f);
  const FreeBodyFactor llt(M);
  Mat73 W;
  Mat3 G;
  delassus(llt, R, W, G);
  const Vec7 nu = speeds_of(x);
  const Vec3 v_minus = apply_J(R, nu);
  const Vec3 b = (1.0 + e) * v_minus;
  ImpactResult res;
  const double T0 = hybrid_kinetic_energy(m, x);
  // Stick: xi = b + G P = 0.
  const Vec3 P_stick = -G.ldlt().solve(b);
  if (P_stick.z() >= 0.0 && P_stick.head<2>().norm() <= d.mu * P_stick.z() * (1.0 + 1e-12)) {
    res.impulse = P_stick;
    res.stick = true;
  } else {
    FrictionDirection fd;
    Vec2 guess = v_minus.head<2>();
    if (guess.norm() == 0) guess = -P_stick.head<2>();
    if (friction_circle_direction(G, b, d.mu, guess, fd)) {
      res.impulse = Vec3(-d.mu * fd.d.x(), -d.mu * fd.d.y(), 1.0) * fd.N;
    } else {
      // Painleve at impact: no sliding impulse with (G n)_z > 0. Resolved as the sticking
      // impulse (flagged by the caller).
      res.painleve = true;
      res.impulse = P_stick;
      res.stick = true;
    }
  }
  const Vec7 nu_plus = nu + W * res.impulse;
  x[kVx] = nu_plus[0];
  x[kVy] = nu_plus[1];
  x[kVz] = nu_plus[2];
  x.segment<3>(kWx) = nu_plus.segment<3>(3);
  if (!d.motor_locked) x[kPhidot] = nu_plus[6];
  res.energy_loss = T0 - hybrid_kinetic_energy(m, x);
  return res;
}

bool HybridOptions::IsValid(std::string* why) const {
  if (!integrator.IsValid(why)) return false;
  auto fail = [&](const char* msg) {
    if (why) *why = msg;
    return false;
  };
  if (!(stick_speed > 0 && stick_speed < 1e-2)) return fail("stick_speed must be in (0, 0.01) m/s");
  if (!(rk4_stick_steps >= 0 && rk4_stick_steps <= 16)) return fail("rk4_stick_steps must be in [0, 16]");
  if (!(min_bounce_speed >= 0 && std::isfinite(min_bounce_speed))) {
    return fail("min_bounce_speed must be >= 0");
  }
  if (!(painleve_margin >= 0 && painleve_margin < 1)) return fail("painleve_margin must be in [0, 1)");
  if (!(rk4_energy_tol > 0)) return fail("rk4_energy_tol must be > 0 (infinity: no energy test)");
  if (!(rk4_rotation_limit > 0)) return fail("rk4_rotation_limit must be > 0 rad (infinity: no limit)");
  return true;
}

// ---------------------------------------------------------------------------------------
// The simulator.

// The SUNDIALS objects (dynamics/cvode_handle.hpp) and this simulator's use of them.
struct HybridIntegrator::Cvode : CvodeHandle {
  explicit Cvode(bool use_adams) : CvodeHandle(17, use_adams) {}
  bool initialized = false;
  const StopFunction* stop = nullptr;
};

namespace {
constexpr int kNumEvents = 4;
}  // namespace

struct HybridCallbacks {
  static int rhs(realtype, N_Vector y, N_Vector ydot, void* user) {
    auto* self = static_cast<HybridIntegrator*>(user);
    const Eigen::Map<const HybridVector> x(NV_DATA_S(y));
    HybridVector out;
    hybrid_derivative(self->model_, x, self->u_, self->mode_, self->slip_hint_, out);
    Eigen::Map<HybridVector>(NV_DATA_S(ydot)) = out;
    ++self->n_rhs_;
    return 0;
  }
  // As the rolling integrator: angles against one radian, the rest against |y_i|.
  static int error_weights(N_Vector y, N_Vector w, void* user) {
    const auto* self = static_cast<const HybridIntegrator*>(user);
    const double rtol = self->options_.integrator.rtol, atol = self->options_.integrator.atol;
    const double* Y = NV_DATA_S(y);
    double* Wt = NV_DATA_S(w);
    constexpr double kUlps = 100.0 * std::numeric_limits<double>::epsilon();
    for (int i = 0; i < 17; ++i) {
      double scale = std::abs(Y[i]);
      if (i >= kQw && i <= kPhi) scale = std::max(1.0, kUlps * scale / rtol);
      Wt[i] = 1.0 / (rtol * scale + atol);
    }
    return 0;
  }
  static int roots(realtype, N_Vector y, realtype* g, void* user) {
    auto* self = static_cast<HybridIntegrator*>(user);
    const Eigen::Map<const HybridVector> x(NV_DATA_S(y));
    HybridVector xd;
    HybridContact c;
    const HybridVector xx = x;
    // The rolling force only where the stick event reads it (a slide from rest).
    hybrid_derivative(self->model_, xx, self->u_, self->mode_, self->slip_hint_, xd, &c, kSlipDirSpeed,
                      self->slip_from_rest_);
    ++self->n_rhs_;
    self->event_values(xx, c, self->cv_->stop, g);
    return 0;
  }
};

HybridIntegrator::HybridIntegrator(const Model& model, const HybridOptions& options)
    : model_(model), options_(options) {
  std::string why;
  if (!options_.IsValid(&why)) throw InputError("hybrid options: " + why);
  if (options_.integrator.method == IntegrationMethod::kRk4) return;
  cv_ = std::make_unique<Cvode>(options_.integrator.method == IntegrationMethod::kCvodeAdams);
}

HybridIntegrator::~HybridIntegrator() = default;

void HybridIntegrator::event_values(const HybridVector& x, const HybridContact& c,
                                    const StopFunction* stop, double g[4]) const {
  const Design& d = model_.design();
  g[0] = g[1] = g[2] = 1.0;
  switch (mode_) {
    case ContactMode::kRolling:
      g[0] = c.normal;                             // lift-off
      g[1] = d.mu * c.normal - c.tangential;       // friction limit
      break;
    case ContactMode::kSliding:
      g[0] = c.normal;                             // lift-off
      // Slip along the reference direction (fixed between restarts): crosses zero when the
      // slip stops, also if a step overshoots (|v_C| would not).
      // Without friction the slip passes through zero smoothly and never sticks.
      if (d.mu > 0.0) g[1] = c.slip.head<2>().dot(slip_hint_) - options_.stick_speed;
      // A slip started from rest is below the stick speed from its start, so the function
      // above cannot cross: if friction comes to suffice again before the slip has grown
      // past it (the rolling force -G^-1 b back inside the cone), the slip hovers at
      // 1e-8 m/s, where Coulomb's direction makes the ODE so stiff that CVODE crawled at 3e-9
      // s steps into its step limit (`original`, VMC seed 2, trial 57). The event also fires
      // there (both below zero), and the stick follows. (RK4's step-start stick test covers
      // the case; RK4 is left as it was.)
      if (d.mu > 0.0 && slip_from_rest_ && options_.integrator.method != IntegrationMethod::kRk4) {
        const Vec3& F = c.rolling_force;
        g[1] = std::max(g[1], F.head<2>().norm() - d.mu * F.z());
      }
      g[2] = c.painleve_denominator - options_.painleve_margin;
      break;
    case ContactMode::kFlight:
      // Touchdown. Flight is entered at z = R exactly (lift-off, Painleve), where z - R is
      // zero, not positive: a ball that falls at once (a lift-off by a command change that
      // leaves N barely negative) would never cross it, in RK4's bracket as in CVODE's
      // root finding, and fell through the floor. Touchdown is therefore located a hair
      // below R (1e-10 R, 1e-11 m: far below any tolerance), so the function starts > 0.
      g[0] = x[kZ] - d.R + 1e-10 * d.R;
      break;
  }
  g[3] = stop ? (*stop)(x.head<11>()) : 1.0;
}

void HybridIntegrator::sync() {
  x_.segment<4>(kQw).normalize();
  x11_ = x_.head<11>();
}

void HybridIntegrator::enter(ContactMode mode, double t) {
  if (mode == mode_) return;
  ++events_.transitions;
  if (mode == ContactMode::kFlight && !events_.lift_off) {
    events_.lift_off = true;
    events_.lift_off_time = t;
  }
  if (mode == ContactMode::kSliding && !events_.friction_exceeded) {
    events_.friction_exceeded = true;
    events_.friction_time = t;
  }
  mode_ = mode;
  need_restart_ = true;
}

void HybridIntegrator::painleve_at(double t) {
  if (!events_.painleve) {
    events_.painleve = true;
    events_.painleve_time = t;
  }
}

// Sliding at the Painleve margin ((G n)_z <= 0): with the free normal acceleration of C
// upward the contact-free solution is consistent (take it); otherwise there is none and the
// floor stops the slip impulsively (impact without collision, the stick of touchdown()).
void HybridIntegrator::resolve_painleve(double t) {
  painleve_at(t);
  Mat7 M;
  Vec7 f;
  free_mass_matrix_and_force(model_, x_, u_, M, f);
  const Vec3 b = apply_J(model_.design().R, FreeBodyFactor(M).solve(f));
  if (b.z() >= 0.0) {
    enter(ContactMode::kFlight, t);
  } else {
    // A slide that began at this very instant from rolling at the friction limit, and meets
    // the margin before it has any extent (RK4: within rk4_step / 64), had no consistent
    // start: its start direction lay next to the Painleve wedge (mu |g| > 1) and the slip,
    // growing from zero, turned into it at once. The stick puts the ball back in the rolling
    // state it left, where the same start would be found again, forever (docs/dynamics.md
    // §12.2 "Painleve chatter"): the rolling mode instead keeps rolling at this instant,
    // flagged, as where the friction-circle search finds no start at all.
    if (std::abs(t - t_slip_start_) <= 1e-12) t_keep_rolling_ = t;
    stick_impulse(t);
  }
}

bool HybridIntegrator::rk4_stick_reachable(const HybridContact& c) const {
  const double h = options_.rk4_stick_steps * options_.integrator.rk4_step;
  return options_.integrator.method == IntegrationMethod::kRk4 && h > 0.0 &&
         model_.design().mu > 0.0 && stick_within(c, h, model_.design().mu);
}

// Impulsive stick onto rolling (touchdown projection: the momentum about C and the block's
// axle momentum are unchanged); its energy loss is dissipated work.
void HybridIntegrator::stick_impulse(double t) {
  const double E0 = hybrid_energy(model_, x_);
  const BallState s = from_vector(x_.head<11>());
  const StateVector xr = touchdown(model_, s.p_WO, s.q_WB, s.phi,
                                   Vec3(x_[kVx], x_[kVy], x_[kVz]), s.w_WB_W, s.phidot);
  const double w_motor = x_[kWorkMotor], w_lost = x_[kWorkLost];
  x_ = hybrid_from_rolling(model_, xr);
  x_[kWorkMotor] = w_motor;
  x_[kWorkLost] = w_lost + (E0 - hybrid_energy(model_, x_));
  enter(ContactMode::kRolling, t);
}

void HybridIntegrator::resolve_mode(double t) {
  const Design& d = model_.design();
  const double R = d.R;
  // Back on the floor (z = R, v_z = 0) after a touchdown: roll if C barely slips, else slide
  // along the slip.
  auto land = [&]() {
    x_[kZ] = R;
    x_[kVz] = 0.0;
    const Vec3 s = slip_velocity(model_, x_);
    const double speed = s.head<2>().norm();
    if (speed <= 10.0 * options_.stick_speed && d.mu > 0.0) {
      stick_impulse(t);
    } else {
      if (speed > 0.0) slip_hint_ = s.head<2>() / speed;
      enter(ContactMode::kSliding, t);
    }
  };
  // A slip that starts in this call (from rolling at the friction limit) starts at zero
  // speed: it must not be mistaken for one that has just stopped.
  bool slip_starting = false;
  for (int pass = 0; pass < 8; ++pass) {
    switch (mode_) {
      case ContactMode::kRolling: {
        x_[kZ] = R;
        x_[kVx] = R * x_[kWy];
        x_[kVy] = -R * x_[kWx];
        x_[kVz] = 0.0;
        const StateVector x11 = x_.head<11>();
        const ContactForce cf = offered(x11) ? offer_.cf : contact_force(model_, x11, u_);
        events_.min_normal = std::min(events_.min_normal, cf.normal);
        if (std::isfinite(cf.friction_ratio)) {
          events_.max_friction_ratio = std::max(events_.max_friction_ratio, cf.friction_ratio);
        }
        if (cf.normal > 0.0 && cf.friction_ratio < 1.0) return;
        // The rolling force is not feasible (N <= 0, or beyond the cone). With G and the
        // free slip acceleration b of C:
        Mat7 M;
        Vec7 f;
        free_mass_matrix_and_force(model_, x_, u_, M, f);
        const FreeBodyFactor llt(M);
        Mat73 W;
        Mat3 G;
        delassus(llt, R, W, G);
        const Vec3 b = apply_J(R, llt.solve(f));
        // Lift-off is consistent only when C, released, accelerates away from the floor
        // (b_z >= 0). N <= 0 alone does not say so: the rolling force's tangential part
        // may be what held the ball up, and a ball released with b_z < 0 sinks into the
        // floor (it fell through it before this check). Then it slides instead.
        if (cf.normal <= 0.0 && b.z() >= 0.0) {
          enter(ContactMode::kFlight, t);
          continue;
        }
        // A slide started here has just ended in the Painleve rule's stick (resolve_painleve):
        // no consistent start, keep rolling (flagged) until the next restart.
        if (std::abs(t - t_keep_rolling_) <= 1e-12) {
          painleve_at(t);
          return;
        }
        // Friction limit (or N <= 0 with b_z < 0): start sliding in the consistent direction
        // (slip accelerating along d while friction -mu N d opposes it, N >= 0).
        FrictionDirection fd;
        const Vec2 guess = cf.F_C.head<2>().norm() > 0 ? Vec2(-cf.F_C.head<2>()) : slip_hint_;
        if (friction_circle_direction(G, b, d.mu, guess, fd) &&
            fd.denominator > options_.painleve_margin) {
          slip_hint_ = fd.d;
          enter(ContactMode::kSliding, t);
          slip_starting = true;
          t_slip_start_ = t;
          continue;
        }
        // Painleve: no consistent sliding start. The model keeps rolling (the floor
        // supplies the force the constraint needs) and flags it.
        painleve_at(t);
        return;
      }
      case ContactMode::kSliding: {
        x_[kZ] = R;
        x_[kVz] = 0.0;
        HybridVector xd;
        HybridContact c;
        hybrid_derivative(model_, x_, u_, mode_, slip_hint_, xd, &c);
        const double speed = c.slip.head<2>().norm();
        slip_from_rest_ = speed <= options_.stick_speed;
        if (c.painleve_denominator <= options_.painleve_margin) {
          resolve_painleve(t);
          continue;
        }
        if (c.normal <= 0.0) {
          enter(ContactMode::kFlight, t);
          continue;
        }
        // The slip that ends in the stick: below 10 stick_speed, or (RK4) one that the present
        // deceleration along the slip, -a_t.d with a_t the tangential slip acceleration
        // J nu' of (H3), removes within rk4_stick_steps steps, or (RK4) one that an impulse in
        // the cone stops within them (rk4_stick_reachable: also a slip whose direction turns).
        double v_stick = 10.0 * options_.stick_speed;
        if (options_.integrator.method == IntegrationMethod::kRk4 && speed > 0.0) {
          const Vec2 a_t(xd[kVx] - R * xd[kWy], xd[kVy] + R * xd[kWx]);
          const double decel = -a_t.dot(c.slip.head<2>()) / speed;
          v_stick = std::max(v_stick, options_.rk4_stick_steps * options_.integrator.rk4_step * decel);
        }
        if ((speed <= v_stick || rk4_stick_reachable(c)) && d.mu > 0.0) {
          if (slip_starting) return;
          stick_impulse(t);
          continue;
        }
        if (speed > 0.0) slip_hint_ = c.slip.head<2>() / speed;  // the stick event's reference
        return;
      }
      case ContactMode::kFlight: {
        const double gap = x_[kZ] - R;
        if (gap > 1e-9 * R || x_[kVz] > options_.min_bounce_speed) return;
        if (x_[kVz] >= 0.0) {
          if (gap >= 0.0) return;  // flight just entered at z = R: the ball leaves the floor
          // A touchdown located without approach speed: a hop shorter than the step (C's
          // lift-off acceleration was tiny and turned), which the step's interpolant places
          // at its start. The ball is back in contact, without an impact.
          land();
          continue;
        }
        const HybridVector before = x_;
        ImpactResult imp = apply_impact(model_, x_, d.restitution);
        if (d.restitution > 0.0 && x_[kVz] <= options_.min_bounce_speed) {
          // A bounce too slow to matter ends in contact: the impact is taken as plastic.
          x_ = before;
          imp = apply_impact(model_, x_, 0.0);
        }
        ++events_.impacts;
        if (imp.painleve) painleve_at(t);
        x_[kWorkLost] += imp.energy_loss;
        x_[kZ] = R;
        if (x_[kVz] > options_.min_bounce_speed) return;  // bounces: stays in flight
        land();  // v_z is zero to rounding after a plastic impact
        continue;
      }
    }
  }
}

void HybridIntegrator::reset(const StateVector& x, double t) {
  reset_hybrid(hybrid_from_rolling(model_, x), ContactMode::kRolling, t);
}

void HybridIntegrator::reset_hybrid(const HybridVector& x, ContactMode mode, double t) {
  x_ = x;
  x_.segment<4>(kQw).normalize();
  mode_ = mode;
  if (mode != ContactMode::kFlight) {
    x_[kZ] = model_.design().R;
    x_[kVz] = 0.0;
  }
  // The mode below is resolved under the command last set (set_control before reset;
  // GoalTask::reset sets 0, so a reused simulator starts a trial as a fresh one does), and
  // the slip reference is this state's own, never the previous run's.
  const Vec3 s = slip_velocity(model_, x_);
  slip_hint_ = s.head<2>().norm() > 0 ? Vec2(s.head<2>().normalized()) : Vec2::UnitX();
  t_ = t;
  t_hold_ = t;
  events_ = ContactEvents{};
  t_slip_start_ = t_keep_rolling_ = -kInf;  // a new run's clock: no earlier run's instants
  resolve_mode(t);
  sync();
  need_restart_ = true;
}

void HybridIntegrator::set_control(double u, double t_hold) {
  if (!(t_hold >= t_)) throw std::invalid_argument("set_control: t_hold before current time");
  u_ = u;
  t_hold_ = t_hold;
  need_restart_ = true;
}

CentreMotion HybridIntegrator::centre_motion() const {
  CentreMotion c;
  c.mode = mode_;
  c.z = x_[kZ];
  c.v = Vec3(x_[kVx], x_[kVy], x_[kVz]);
  return c;
}

HybridContact HybridIntegrator::contact() const {
  HybridVector xd;
  HybridContact c;
  hybrid_derivative(model_, x_, u_, mode_, slip_hint_, xd, &c);
  return c;
}

ContactForce HybridIntegrator::floor_force() const {
  const HybridContact hc = contact();
  ContactForce cf;
  cf.F_C = hc.F_C;
  cf.normal = hc.normal;
  cf.tangential = hc.tangential;
  cf.friction_ratio = hc.friction_ratio;
  return cf;
}

double HybridIntegrator::model_energy() const { return hybrid_energy(model_, x_); }

bool HybridIntegrator::advance(double t_target, const StopFunction* stop) {
  if (options_.integrator.method == IntegrationMethod::kRk4) {
    return advance_one_lane(*this, model_, u_, t_target, stop);  // the lanes run this code
  }
  check_target_and_restart(t_target);
  return advance_cvode(t_target, stop);
}

namespace {
void add_mode_time(ContactEvents& ev, ContactMode mode, double dt) {
  switch (mode) {
    case ContactMode::kRolling: ev.time_rolling += dt; break;
    case ContactMode::kSliding: ev.time_sliding += dt; break;
    case ContactMode::kFlight: ev.time_flight += dt; break;
  }
}
// Events at (nearly) one instant beyond this many mean a grazing / Zeno configuration
// the event logic cannot resolve.
constexpr int kMaxEventsAtOneTime = 64;
// The energy test at rk4_step / 64, where a step cannot be refined: a blow-up only, |ΔB| above
// the whole scale m g R + T(x0). A sound step there is off by ~1e-6 of it; since the stick
// test (docs/dynamics.md §12.2 "Sliding near stick") no state taken in VMC 500 trials, seeds
// 0-8, on `optimized` and the found body is off by 1e-3 of it (before: 0.97); the chatter's
// was 2.4e5.
constexpr double kFinestEnergyTol = 1.0;
// x.allFinite() && y.allFinite() in one vectorized pass (it runs at every RK4 step end):
// v * 0 is +-0 for a finite v and NaN for an infinite or NaN one, and a sum of +-0 terms
// is +-0 while a NaN term makes it NaN.
inline bool all_finite(const HybridVector& x, const HybridVector& y) {
  return (x.array() * 0.0).sum() + (y.array() * 0.0).sum() == 0.0;
}
}  // namespace

bool HybridIntegrator::advance_cvode(double t_target, const StopFunction* stop) {
  Cvode& c = *cv_;
  int stuck = 0;
  double t_last_event = -kInf;
  for (;;) {
    if (need_restart_) {
      Eigen::Map<HybridVector>(NV_DATA_S(c.y)) = x_;
      if (!c.initialized) {
        check_cvode_call(CVodeInit(c.mem, &HybridCallbacks::rhs, t_, c.y), "CVodeInit");
        check_cvode_call(CVodeSetUserData(c.mem, this), "CVodeSetUserData");
        check_cvode_call(CVodeWFtolerances(c.mem, &HybridCallbacks::error_weights), "CVodeWFtolerances");
        check_cvode_call(CVodeSetMaxNumSteps(c.mem, options_.integrator.max_steps), "CVodeSetMaxNumSteps");
        check_cvode_call(c.attach_solver(), "CVodeSetNonlinearSolver/CVodeSetLinearSolver");
        check_cvode_call(CVodeRootInit(c.mem, kNumEvents, &HybridCallbacks::roots), "CVodeRootInit");
        int dirs[kNumEvents] = {-1, -1, -1, -1};
        check_cvode_call(CVodeSetRootDirection(c.mem, dirs), "CVodeSetRootDirection");
        // After a transition some event functions start at zero (the gap after lift-off).
        check_cvode_call(CVodeSetNoInactiveRootWarn(c.mem), "CVodeSetNoInactiveRootWarn");
        c.initialized = true;
      } else {
        check_cvode_call(CVodeReInit(c.mem, t_, c.y), "CVodeReInit");
      }
      check_cvode_call(CVodeSetStopTime(c.mem, t_hold_), "CVodeSetStopTime");
      need_restart_ = false;
    }
    c.stop = stop;
    if (t_target <= t_) {
      c.stop = nullptr;
      return false;
    }
    realtype t_ret = t_;
    const int flag = CVode(c.mem, t_target, c.y, &t_ret, CV_NORMAL);
    check_cvode_step(flag, t_ret);
    x_ = Eigen::Map<const HybridVector>(NV_DATA_S(c.y));
    const double t_new = flag == CV_ROOT_RETURN ? t_ret : t_target;
    add_mode_time(events_, mode_, t_new - t_);
    t_ = t_new;
    if (flag == CV_ROOT_RETURN) {
      int found[kNumEvents] = {0, 0, 0, 0};
      check_cvode_call(CVodeGetRootInfo(c.mem, found), "CVodeGetRootInfo");
      need_restart_ = true;
      if (found[3] != 0 && stop) {
        sync();
        c.stop = nullptr;
        return true;
      }
      stuck = (t_ - t_last_event <= 1e-12) ? stuck + 1 : 0;
      t_last_event = t_;
      if (stuck > kMaxEventsAtOneTime) {
        throw std::runtime_error("hybrid contact: events do not resolve at t = " +
                                 std::to_string(t_) + " s (grazing contact)");
      }
      x_.segment<4>(kQw).normalize();
      resolve_mode(t_);
      sync();
      continue;
    }
    if (flag == CV_TSTOP_RETURN) need_restart_ = true;
    sync();
    c.stop = nullptr;
    return false;
  }
}

// RK4 with event location: every span (the rest of the advance) is split into equal steps
// as the rolling integrator splits it, so that a rolling run is the rolling model's run;
// each step's end is checked for events, the earliest crossing located on the step's cubic
// Hermite interpolant by bisection, the transition applied, and the rest re-planned.
void HybridIntegrator::check_target_and_restart(double t_target) {
  if (t_target > t_hold_ + 1e-12) {
    throw std::invalid_argument("advance: target beyond the held command's interval");
  }
  if (need_restart_) {
    x_.segment<4>(kQw).normalize();
    resolve_mode(t_);  // a command change can make the current mode infeasible
    sync();
  }
}

void HybridIntegrator::begin_advance(double t_target, const StopFunction* stop) {
  if (options_.integrator.method != IntegrationMethod::kRk4) {
    throw std::logic_error("begin_advance: the lane protocol is for RK4 only");
  }
  check_target_and_restart(t_target);
  need_restart_ = false;
  Rk4Run& r = rk4_;
  r.active = false;
  r.hit = false;
  if (!x_.allFinite()) {
    // A trial whose state has gone non-finite has failed and stays so; it runs on to its
    // time limit. Stepping it would only cost: every step's end is non-finite, so each is
    // rejected down to rk4_step / 64 (5,081 right-hand sides per 0.1 s tick, 90 % of the
    // ideal source's hybrid cost before rk4_rotation_limit). It is carried to the target.
    add_mode_time(events_, mode_, t_target - t_);
    t_ = t_target;
    sync();
    offer_.valid = false;
    return;
  }
  r.stop = stop;
  r.t_target = t_target;
  r.stuck = 0;
  r.restarts = 0;
  r.t_restart = -kInf;
  r.level = 0;
  rk4_next_span();
  if (r.active && mode_ == ContactMode::kRolling && r.stage == 0 && offered(r.xs)) {
    feed_stage(offer_.x_dot, &offer_.cf);  // the span's first stage, as the lanes would feed it
  }
  offer_.valid = false;
  rk4_run_scalar();
}

void HybridIntegrator::offer_rolling_stage(const StateVector& x, double u, const StateVector& x_dot,
                                           const ContactForce& cf, bool has_pivot, double pivot) {
  offer_.valid = true;
  offer_.u = u;
  offer_.x = x;
  offer_.x_dot = x_dot;
  offer_.cf = cf;
  offer_.has_pivot = has_pivot;
  offer_.pivot = pivot;
}

bool HybridIntegrator::offered(const StateVector& x) const {
  return offer_.valid && std::memcmp(&offer_.u, &u_, sizeof u_) == 0 &&
         std::memcmp(offer_.x.data(), x.data(), sizeof(double) * 11) == 0;
}

void HybridIntegrator::rk4_next_span(bool fresh) {
  Rk4Run& r = rk4_;
  if (!(r.t_target - t_ > 1e-14)) {
    t_ = r.t_target;
    sync();
    r.active = false;
    return;
  }
  const IntegratorOptions& io = options_.integrator;
  if (fresh) {
    double lambda = 0.0;
    const Design& d = model_.design();
    r.h_base = io.rk4_step;
    if (mode_ == ContactMode::kRolling) {
      // At the offered state (the tick's start, bit for bit) the screen's LDL^T pivot is the
      // lanes' (the same operations as stiffness_limited_step's own factorization).
      const StateVector x11 = x_.head<11>();
      r.h_base = offer_.has_pivot && offered(x11)
                     ? stiffness_limited_step_from_pivot(model_, x11, io.rk4_step, io.rk4_stiffness_limit,
                                                         offer_.pivot)
                     : stiffness_limited_step(model_, x11, io.rk4_step, io.rk4_stiffness_limit);
    } else {
      const double cdamp = d.tau_max * model_.inv_no_load_speed() + d.motor_damping;
      if (cdamp > 0.0 && !d.motor_locked) {
        Mat7 M;
        Vec7 f;
        free_mass_matrix_and_force(model_, x_, u_, M, f);
        lambda = cdamp * FreeBodyFactor(M).solve(Vec7(Vec7::Unit(6)))[6];
      }
    }
    if (lambda * r.h_base > io.rk4_stiffness_limit) r.h_base = io.rk4_stiffness_limit / lambda;
    // Fast rotation (HybridOptions::rk4_rotation_limit): Omega h <= limit, Omega the faster
    // of the block's rate on its axle and the shell's. The ideal torque source has no
    // back-EMF, hence no stiffness limit, and spins the block to thousands of rad/s in flight.
    const double omega = std::max(std::abs(x_[kPhidot]), x_.segment<3>(kWx).norm());
    if (omega * r.h_base > options_.rk4_rotation_limit) r.h_base = options_.rk4_rotation_limit / omega;
  }
  // Level L of refinement: steps of h_base / 2^L over the interval being refined.
  const double h_max = std::ldexp(r.h_base, -r.level);
  r.t_span_end = r.level > 0 ? r.fine_end[r.level - 1] : r.t_target;
  const double span = r.t_span_end - t_;
  r.n = std::max(1, static_cast<int>(std::ceil(span / h_max - 1e-9)));
  r.h = span / r.n;
  r.i = 0;
  r.active = true;
  if (fresh) {
    r.stage = 0;  // k1 at the span's start, with the contact quantities
    rk4_stage_state(x_);
  } else {
    rk4_begin_step();  // x_ is a step end: its derivative is r.k1, its contact r.c0
  }
}

// The step [t0, t1] is not trusted: x_ is still its start; the interval is re-done at half
// the step (two steps), then the plan returns to the step before (rk4_end_step).
void HybridIntegrator::rk4_reject() {
  Rk4Run& r = rk4_;
  r.fine_end[r.level] = r.t1;
  ++r.level;
  rk4_next_span(false);
}

// The mode resolved at t_ (after an event or at a state outside its domain), and the steps
// for the rest of the advance re-planned in it from the unrefined level.
void HybridIntegrator::rk4_resolve_and_replan() {
  resolve_mode(t_);
  sync();
  rk4_.level = 0;
  rk4_next_span();
}

bool HybridIntegrator::rk4_restart_here() {
  Rk4Run& r = rk4_;
  r.restarts = (t_ - r.t_restart <= 1e-12) ? r.restarts + 1 : 0;
  r.t_restart = t_;
  return r.restarts <= kMaxEventsAtOneTime;
}

inline void HybridIntegrator::rk4_begin_step(const double* g_end) {
  Rk4Run& r = rk4_;
  r.t0 = t_;
  r.t1 = (r.i == r.n - 1) ? r.t_span_end : r.t0 + r.h;
  if (mode_ == ContactMode::kRolling && g_end) {
    // The lanes' common case (inline): the previous step's end values at this very state,
    // and the stage-1 state left to rk4_stage1_state(), where it is asked for.
    std::copy(g_end, g_end + kNumEvents, r.g0);
    r.xs_deferred = true;
    r.stage = 1;
    return;
  }
  rk4_begin_step_rest(g_end);
}

void HybridIntegrator::rk4_begin_step_rest(const double* g_end) {
  Rk4Run& r = rk4_;
  if (mode_ == ContactMode::kRolling) {
    // (Rolling steps always start inside their domain.)
    event_values(x_, r.c0, r.stop, r.g0);
    r.xs_deferred = true;  // rk4_stage1_state(), where the state is asked for
    r.stage = 1;
    return;
  }
  if (mode_ == ContactMode::kSliding && r.c0.slip.head<2>().norm() > 1e-9) {
    slip_hint_ = r.c0.slip.head<2>().normalized();  // reference for this step's stick test
  }
  if (g_end && mode_ != ContactMode::kSliding) {
    // The previous step's end values at this very state: the same numbers (only sliding's
    // stick function reads the reference just refreshed).
    std::copy(g_end, g_end + kNumEvents, r.g0);
  } else {
    event_values(x_, r.c0, r.stop, r.g0);
  }
  if (mode_ == ContactMode::kSliding && t_ - t_slip_start_ > 1e-12 && rk4_stick_reachable(r.c0) &&
      rk4_restart_here()) {
    // A slip that friction stops within the step is stuck at its start, not stepped: near
    // stick the sliding ODE is stiff beyond RK4's reach (docs/dynamics.md §12.2 "Sliding near
    // stick"). (A slide started at this instant starts from zero slip, outside the test.)
    rk4_resolve_and_replan();
    return;
  }
  if (mode_ == ContactMode::kSliding && (r.g0[0] < 0.0 || r.g0[2] <= 0.0)) {
    // A sliding step must start inside the sliding mode's domain (N >= 0, D above the
    // Painleve margin); resolve_mode() sees to it at every restart and event, and an
    // accepted step ends inside (else its end shows a crossing). Should a state get here
    // outside all the same, it is re-resolved (sliding -> flight at N < 0, the Painleve
    // rule at D <= margin) before it is stepped. (NaN compares false: a non-finite state
    // is stepped on and ends the trial as a failure; so is a state that does not resolve
    // after kMaxEventsAtOneTime tries at one instant.)
    if (rk4_restart_here()) {
      rk4_resolve_and_replan();
      return;
    }
  }
  rk4_stage_state(x_ + 0.5 * r.h * r.k1);
  r.stage = 1;
}

void HybridIntegrator::rk4_stage1_state() {
  // rk4_begin_step's stage state (x_ and k1 have not changed since; stage 1 is pending):
  // the 17-entry expression's reduced part, as rk4_stage_state takes it.
  rk4_.xs = (x_ + 0.5 * rk4_.h * rk4_.k1).head<11>();
  rk4_.xs_deferred = false;
}

inline bool HybridIntegrator::rk4_accept(const double* g1) {
  Rk4Run& r = rk4_;
  add_mode_time(events_, mode_, r.t1 - r.t0);
  t_ = r.t1;
  if (++r.i < r.n) {
    rk4_begin_step(g1);
    return true;
  }
  if (r.level > 0) {
    // The end of a refined interval (and of every enclosing one that ends here): the rest
    // is planned at the step before the rejection, from this step end's derivative.
    while (r.level > 0 && !(r.fine_end[r.level - 1] - t_ > 1e-14)) --r.level;
    if (r.level > 0 || r.t_target - t_ > 1e-14) {
      rk4_next_span(false);
      return false;
    }
  }
  sync();
  rk4_next_span();
  return false;
}

void HybridIntegrator::rk4_feed(const HybridVector& xd, const HybridContact* c) {
  Rk4Run& r = rk4_;
  const double h = r.h;
  switch (r.stage) {
    case 0:
      ++n_rhs_;
      r.k1 = xd;
      r.c0 = *c;
      rk4_begin_step();
      break;
    case 1:
      r.k2 = xd;
      rk4_stage_state(x_ + 0.5 * h * r.k2);
      r.stage = 2;
      break;
    case 2:
      r.k3 = xd;
      rk4_stage_state(x_ + h * r.k3);
      r.stage = 3;
      break;
    case 3:
      r.k4 = xd;
      r.x1 = x_ + (h / 6.0) * (r.k1 + 2.0 * r.k2 + 2.0 * r.k3 + r.k4);
      r.x1.segment<4>(kQw).normalize();
      rk4_stage_state(r.x1);
      r.stage = 4;
      break;
    default:
      n_rhs_ += 4;
      rk4_end_step(xd, *c);
      return;
  }
}

// (end_lane_step's rolling accept branch is this one's on the lanes' entries: its tests are
// these, and both end in rk4_accept.)
void HybridIntegrator::rk4_end_step(const HybridVector& f1, const HybridContact& c1) {
  Rk4Run& r = rk4_;
  double g1[kNumEvents];
  event_values(r.x1, c1, r.stop, g1);
  bool crossed = false;
  for (int e = 0; e < kNumEvents; ++e) crossed |= (r.g0[e] > 0.0 && g1[e] <= 0.0);
  // A non-finite end is not trusted: the step is re-done at half the step (rk4_reject; the
  // stages that leave the sliding mode's domain were rejected as they were computed).
  const bool finite = all_finite(r.x1, f1);
  if (!finite && r.level < Rk4Run::kMaxLevel) {
    rk4_reject();
    return;
  }
  // Nor is a sliding or flight step that breaks the energy balance (HybridOptions::
  // rk4_energy_tol): |ΔB| > tol (m g R + T(x0)), B = E + W_lost − W_motor. Rolling steps are
  // the rolling model's (stiffness-limited, smooth) and are not tested, so they keep its bits.
  // At rk4_step / 64 (no finer step to try) the test is made on the state taken, the step's
  // end or the event located inside it, against finest_bound (NaN: no test).
  double finest_B0 = 0.0, finest_bound = std::numeric_limits<double>::quiet_NaN();
  if (mode_ != ContactMode::kRolling && finite && std::isfinite(options_.rk4_energy_tol)) {
    const Design& d = model_.design();
    const Kinematics k0 = kinematics(model_, head11(x_));
    const double T0 = kinetic_energy_at(model_, k0, x_);  // once: the scale and B(x0) share it
    const double B0 = T0 + potential_energy_at(model_, k0, x_) + x_[kWorkLost] - x_[kWorkMotor];
    const double B1 = hybrid_energy(model_, r.x1) + r.x1[kWorkLost] - r.x1[kWorkMotor];
    const double scale = model_.m_total() * d.g * d.R + T0;
    if (r.level < Rk4Run::kMaxLevel) {
      if (!(std::abs(B1 - B0) <= options_.rk4_energy_tol * scale)) {
        rk4_reject();
        return;
      }
    } else {
      // There a step is taken as it comes unless it blew up, making or losing more than the
      // whole scale (a chatter at a Painleve pose made 4,079 J out of 0.29 J in one such
      // step, docs/dynamics.md §12.2). Such a state is not one of the ball: it is made
      // non-finite, so that the trial ends as the diverged simulation it is (a failure;
      // VecEnv's EnvDiverged), not going on from it.
      finest_B0 = B0;
      finest_bound = std::max(options_.rk4_energy_tol, kFinestEnergyTol) * scale;
      if (!crossed && !(std::abs(B1 - B0) <= finest_bound)) r.x1.setConstant(std::numeric_limits<double>::quiet_NaN());
    }
  }
  if (!crossed) {
    x_ = r.x1;
    r.k1 = f1;
    r.c0 = c1;
    rk4_accept(g1);
    return;
  }
  // Earliest crossing on the cubic Hermite interpolant of the step, by bisection.
  const IntegratorOptions& io = options_.integrator;
  const double t0 = r.t0, hh = r.t1 - r.t0;
  const HybridVector xa = x_;
  const HybridVector& k1 = r.k1;
  const HybridVector& x1 = r.x1;
  auto interp = [&](double s) {
    const double s2 = s * s, s3 = s2 * s;
    HybridVector xi = (2 * s3 - 3 * s2 + 1) * xa + (s3 - 2 * s2 + s) * hh * k1 +
                      (-2 * s3 + 3 * s2) * x1 + (s3 - s2) * hh * f1;
    xi.segment<4>(kQw).normalize();
    return xi;
  };
  // Event function e on the interpolant. The stop function, the touchdown gap and the
  // slip along the reference direction are functions of the state alone: they are computed
  // here as event_values() computes them, without the right-hand side the others need.
  const Design& d = model_.design();
  auto value_at = [&](double s, int e) {
    const HybridVector xi = interp(s);
    if (e == 3) return (*r.stop)(xi.head<11>());
    if (e == 0 && mode_ == ContactMode::kFlight) return xi[kZ] - d.R + 1e-10 * d.R;
    if (e == 1 && mode_ == ContactMode::kSliding && d.mu > 0.0) {
      Vec3 slip = apply_J(d.R, speeds_of(xi));  // as hybrid_derivative's contact slip
      slip.z() = 0.0;
      return slip.head<2>().dot(slip_hint_) - options_.stick_speed;
    }
    HybridVector xd;
    HybridContact ci;
    hybrid_derivative(model_, xi, u_, mode_, slip_hint_, xd, &ci, kSlipDirSpeed, false);
    ++n_rhs_;
    double g[kNumEvents];
    event_values(xi, ci, r.stop, g);
    return g[e];
  };
  double s_hit = 1.0;
  int which = -1;
  for (int e = 0; e < kNumEvents; ++e) {
    if (!(r.g0[e] > 0.0 && g1[e] <= 0.0)) continue;
    double lo = 0.0, hi = 1.0;
    while ((hi - lo) * hh > io.event_time_tol) {
      const double mid = 0.5 * (lo + hi);
      (value_at(mid, e) > 0.0 ? lo : hi) = mid;
    }
    if (hi < s_hit || which < 0) {
      s_hit = hi;
      which = e;
    }
  }
  x_ = interp(s_hit);
  if (std::isfinite(finest_bound) &&
      !(std::abs(hybrid_energy(model_, x_) + x_[kWorkLost] - x_[kWorkMotor] - finest_B0) <= finest_bound)) {
    x_.setConstant(std::numeric_limits<double>::quiet_NaN());  // blown up (above), not an event
    which = -1;
  }
  add_mode_time(events_, mode_, s_hit * hh);
  t_ = t0 + s_hit * hh;
  if (which == 3) {
    sync();
    r.hit = true;
    r.active = false;
    return;
  }
  r.stuck = (s_hit * hh <= 1e-12) ? r.stuck + 1 : 0;
  if (r.stuck > kMaxEventsAtOneTime) {
    r.active = false;
    throw std::runtime_error("hybrid contact: events do not resolve at t = " +
                             std::to_string(t_) + " s (grazing contact)");
  }
  rk4_resolve_and_replan();
}

// Stages of the sliding and flight modes (the free-body right-hand side, which the lanes do
// not batch) are evaluated here, until a rolling stage is pending or the advance is over.
void HybridIntegrator::rk4_run_scalar() {
  Rk4Run& r = rk4_;
  while (r.active && mode_ != ContactMode::kRolling) {
    HybridVector xd;
    HybridContact c;
    const bool with_contact = r.stage == 0 || r.stage == 4;
    // Inner sliding stages also read the contact quantities, to see a stage leave the
    // sliding mode's domain (N < 0, D at the Painleve margin, or the slip reversed: the
    // stick event) between step ends that show no event.
    const bool check = mode_ == ContactMode::kSliding && r.stage >= 1 && r.stage <= 3;
    // (The stick terms where a step starts: stage 0 and the end, stage 4.)
    hybrid_derivative(model_, r.xs17, u_, mode_, slip_hint_, xd,
                      (with_contact || check) ? &c : nullptr, kSlipDirSpeed, with_contact);
    if (check) {
      // The step-end event functions at the stage: past the lift-off boundary where N < 0
      // (N exactly 0 is still inside), past the stick boundary where the slip along the
      // step's reference has fallen to the stick speed (only if the step started above it:
      // a slip that starts from zero starts below it), at the Painleve margin where D is.
      double g[kNumEvents];
      event_values(r.xs17, c, nullptr, g);
      const bool painleve = !(g[2] > 0.0) || std::isnan(g[0]) || std::isnan(g[1]);
      const bool left = !(g[0] >= 0.0) || (r.g0[1] > 0.0 && !(g[1] > 0.0));
      if ((painleve || left) && r.level < Rk4Run::kMaxLevel) {
        // Rejected whatever the remaining stages give (they are not computed), also when
        // the step's end would show the event: near D = 0 the right-hand side is unbounded
        // (N = -b_z/(G n)_z), and an end past it (N = -6e12) put the lift-off it showed at
        // a slip speed of 1e11 m/s, from where the trial went to NaN.
        n_rhs_ += r.stage;
        rk4_reject();
        continue;
      }
      if (painleve && x_.allFinite() && rk4_restart_here()) {
        // Even a step of rk4_step / 64 meets the Painleve margin: the configuration is
        // taken as reached at the step's start (at most that step early) and resolved by
        // the rule of docs/dynamics.md §12 (flight if b_z >= 0, else the stick impulse).
        n_rhs_ += r.stage;
        resolve_painleve(t_);
        rk4_resolve_and_replan();
        continue;
      }
      // At the finest level a stage past lift-off or the stick is taken as it comes: the
      // step's end shows the event, or the excursion is within rk4_step / 64.
    }
    rk4_feed(xd, with_contact ? &c : nullptr);
  }
}

void HybridIntegrator::feed_stage(const StateVector& k, const ContactForce* cf) {
  Rk4Run& r = rk4_;
  if (r.stage >= 1 && r.stage <= 3) {
    // An inner stage of a rolling step, on the entries that move while rolling: the reduced
    // eleven, v_x, v_y (a_O = w_dot x R e_z) and the motor work; z, v_z and the dissipated
    // work have derivative 0, and x + (h/6)(0 + 2 0 + 2 0 + 0) = x leaves them as they are
    // (none of them is -0). The same arithmetic, entry by entry, as rk4_feed's on all 17.
    if (r.xs_deferred) rk4_stage1_state();  // (pending_stage formed it, if called first)
    const Design& d = model_.design();
    const double h = r.h;
    HybridVector& kk = r.stage == 1 ? r.k2 : r.stage == 2 ? r.k3 : r.k4;
    kk.head<11>() = k;
    kk[kVx] = d.R * k[kWy];
    kk[kVy] = -d.R * k[kWx];
    const double tau = d.motor_locked ? 0.0 : motor_torque(model_, u_, r.xs[kPhidot]);
    kk[kWorkMotor] = tau * r.xs[kPhidot];
    if (r.stage == 1) {
      r.xs = x_.head<11>() + 0.5 * h * k;
      r.stage = 2;
    } else if (r.stage == 2) {
      r.xs = x_.head<11>() + h * k;
      r.stage = 3;
    } else {
      const double c = h / 6.0;
      r.x1 = x_;
      r.x1.head<11>() = x_.head<11>() + c * (r.k1.head<11>() + 2.0 * r.k2.head<11>() +
                                             2.0 * r.k3.head<11>() + k);
      for (int i : {static_cast<int>(kVx), static_cast<int>(kVy), static_cast<int>(kWorkMotor)}) {
        r.x1[i] = x_[i] + c * (r.k1[i] + 2.0 * r.k2[i] + 2.0 * r.k3[i] + r.k4[i]);
      }
      r.x1.segment<4>(kQw).normalize();
      r.xs = r.x1.head<11>();
      r.stage = 4;
    }
    return;
  }
  HybridVector xd;
  if (cf) {
    HybridContact c;
    rolling_extension(model_, u_, rk4_.xs, k, cf, slip_hint_, xd, &c);
    rk4_feed(xd, &c);
  } else {
    rolling_extension(model_, u_, rk4_.xs, k, nullptr, slip_hint_, xd, nullptr);
    rk4_feed(xd, nullptr);
  }
  if (mode_ != ContactMode::kRolling) rk4_run_scalar();  // a transition at this step's end
}

bool HybridIntegrator::end_lane_step(const double* x1, const double* f1, double tau,
                                     const Vec3& F_C, bool finite) {
  constexpr int stride = kLaneStride;
  Rk4Run& r = rk4_;
  const Design& d = model_.design();
  // The common case first, without the 17-entry step end: rk4_end_step's accepted rolling
  // step (no energy test), on the entries that move while rolling. Its tests are
  // rk4_end_step's: event_values in rolling (lift-off N, friction limit mu N - |F_t|, the
  // stop function; N and |F_t| as contact_from_force forms them) against the step start's,
  // and a finite end (x1 and the derivative there; the entries that do not move are x_'s
  // and 0). Anything else goes through rk4_end_step below.
  const double normal = F_C.z(), tangential = F_C.head<2>().norm();
  StateVector x11;
  for (int j = 0; j < 11; ++j) x11[j] = x1[j * stride];
  const double g1[kNumEvents] = {normal, d.mu * normal - tangential, 1.0,
                                 r.stop ? (*r.stop)(x11) : 1.0};
  // (g1[2] = 1 cannot cross.)
  const bool crossed = ((r.g0[0] > 0.0) & (g1[0] <= 0.0)) | ((r.g0[1] > 0.0) & (g1[1] <= 0.0)) |
                       ((r.g0[3] > 0.0) & (g1[3] <= 0.0));
  const double zero = x_[kZ] * 0.0 + x_[kVz] * 0.0 + x_[kWorkLost] * 0.0;
  if (!crossed && finite && zero == 0.0) {
    n_rhs_ += 4;
    x_.head<11>() = x11;
    x_[kVx] = x1[11 * stride];
    x_[kVy] = x1[12 * stride];
    x_[kWorkMotor] = x1[13 * stride];
    for (int j = 0; j < 11; ++j) r.k1[j] = f1[j * stride];
    r.k1[kZ] = 0.0;
    r.k1[kVx] = f1[11 * stride];
    r.k1[kVy] = f1[12 * stride];
    r.k1[kVz] = 0.0;
    r.k1[kWorkMotor] = f1[13 * stride];
    r.k1[kWorkLost] = 0.0;
    HybridContact& c0 = r.c0;  // rolling_extension's contact quantities
    c0.F_C = F_C;
    c0.normal = normal;
    c0.tangential = tangential;
    c0.friction_ratio = normal > 0.0 ? tangential / (d.mu * normal)
                                     : std::numeric_limits<double>::infinity();
    c0.slip.setZero();
    c0.slip_dir = slip_hint_;
    c0.painleve_denominator = 1.0;
    c0.tau = tau;
    return rk4_accept(g1);
  }
  const ContactForce cf = contact_from_force(model_, F_C);
  // What feed_stage's stages 3 and 4 leave for rk4_feed's step end: x1 (z, v_z and the
  // dissipated work unchanged while rolling) and rolling_extension's derivative and contact.
  r.x1 = x_;
  HybridVector xd;
  for (int j = 0; j < 11; ++j) {
    r.x1[j] = x1[j * stride];
    xd[j] = f1[j * stride];
  }
  r.x1[kVx] = x1[11 * stride];
  r.x1[kVy] = x1[12 * stride];
  r.x1[kWorkMotor] = x1[13 * stride];
  xd[kZ] = 0.0;
  xd[kVx] = f1[11 * stride];
  xd[kVy] = f1[12 * stride];
  xd[kVz] = 0.0;
  xd[kWorkMotor] = f1[13 * stride];
  xd[kWorkLost] = 0.0;
  HybridContact c;
  c.F_C = cf.F_C;
  c.normal = cf.normal;
  c.tangential = cf.tangential;
  c.friction_ratio = cf.friction_ratio;
  c.slip_dir = slip_hint_;
  c.tau = tau;
  const int i0 = r.i;
  const double h0 = r.h;
  n_rhs_ += 4;
  rk4_end_step(xd, c);
  if (mode_ != ContactMode::kRolling) rk4_run_scalar();  // a transition at this step's end
  // Only an accepted step followed by another of the same span leaves stage 1 pending with
  // i advanced by one: rejections and events re-plan (i = 0, stage 0 after an event).
  return r.active && mode_ == ContactMode::kRolling && r.stage == 1 && r.i == i0 + 1 && r.h == h0;
}

std::unique_ptr<BallSimulator> make_analytic_simulator(const Model& model,
                                                       const IntegratorOptions& options) {
  if (options.contact == ContactModel::kRolling) return std::make_unique<Integrator>(model, options);
  HybridOptions ho;
  ho.integrator = options;
  return std::make_unique<HybridIntegrator>(model, ho);
}

}  // namespace fizzy
