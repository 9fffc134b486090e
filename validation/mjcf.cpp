#include "validation/mjcf.hpp"

#include <cmath>
#include <cstring>
#include <memory>
#include <sstream>
#include <stdexcept>

#include <mujoco/mujoco.h>

#include "common/error.hpp"

namespace fizzy {

MjIntegrator parse_mj_integrator(const std::string& s) {
  if (s == "euler") return MjIntegrator::kEuler;
  if (s == "rk4") return MjIntegrator::kRk4;
  if (s == "implicit") return MjIntegrator::kImplicit;
  throw InputError("unknown MuJoCo integrator '" + s + "' (allowed: euler, rk4, implicit)");
}

MjCone parse_mj_cone(const std::string& s) {
  if (s == "pyramidal") return MjCone::kPyramidal;
  if (s == "elliptic") return MjCone::kElliptic;
  throw InputError("unknown friction cone '" + s + "' (allowed: pyramidal, elliptic)");
}

std::string to_string(MjIntegrator i) {
  switch (i) {
    case MjIntegrator::kEuler: return "euler";
    case MjIntegrator::kRk4: return "rk4";
    case MjIntegrator::kImplicit: return "implicit";
  }
  return "?";
}

std::string to_string(MjCone c) { return c == MjCone::kPyramidal ? "pyramidal" : "elliptic"; }

bool MujocoOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& msg) {
    if (why) *why = msg;
    return false;
  };
  if (!(timestep > 0 && timestep <= 0.01)) return fail("timestep must be in (0, 0.01] s");
  if (condim != 1 && condim != 3 && condim != 4 && condim != 6) {
    return fail("condim must be 1, 3, 4 or 6");
  }
  if (!(impratio >= 1 && std::isfinite(impratio))) return fail("impratio must be >= 1");
  if (noslip_iterations < 0) return fail("noslip_iterations must be >= 0");
  if (!(noslip_tolerance > 0)) return fail("noslip_tolerance must be > 0");
  // MuJoCo silently raises timeconst to 2 timestep (refsafe); refuse instead of hiding it.
  if (!(solref[0] >= 2 * timestep - 1e-15)) return fail("solref timeconst must be >= 2 timestep");
  if (!(solref[1] > 0)) return fail("solref dampratio must be > 0");
  if (!(solimp[0] > 0 && solimp[0] < 1 && solimp[1] > 0 && solimp[1] < 1 && solimp[2] > 0)) {
    return fail("solimp must have 0 < dmin, dmax < 1 and width > 0");
  }
  if (!(torsional_friction >= 0 && rolling_friction >= 0)) {
    return fail("torsional/rolling friction must be >= 0");
  }
  if (solver_iterations <= 0) return fail("solver_iterations must be > 0");
  if (!(solver_tolerance >= 0)) return fail("solver_tolerance must be >= 0");
  if (!(tiny_inertia > 0 && tiny_inertia < 1e-6)) return fail("tiny_inertia must be in (0, 1e-6)");
  if (!(skid_speed > 0)) return fail("skid_speed must be > 0");
  return true;
}

std::string build_mjcf(const Model& model, const MujocoOptions& o) {
  std::string why;
  if (!o.IsValid(&why)) throw InputError("MuJoCo options: " + why);
  const Design& d = model.design();
  if (d.motor_locked) {
    // The braked motor exists only for the analytic rigid-ball checks.
    throw InputError("design.motor_locked is not supported by the MuJoCo backend");
  }
  const double eps = o.tiny_inertia;
  const double I_s = model.shell_inertia();
  const double I_ax = model.axle_inertia();
  const double half_L = 0.5 * model.axle_length();
  // MuJoCo clamps friction coefficients below mjMINMU = 1e-5; write what it will use.
  const double mu_spin = std::max(o.torsional_friction, 1e-5);
  const double mu_roll = std::max(o.rolling_friction, 1e-5);

  std::ostringstream x;
  x.precision(17);
  auto v3 = [&](double a, double b, double c) {
    std::ostringstream s;
    s.precision(17);
    s << a << ' ' << b << ' ' << c;
    return s.str();
  };
  x << "<mujoco model=\"fizzy\">\n"
    << "  <compiler angle=\"radian\" inertiafromgeom=\"false\"/>\n"
    << "  <option timestep=\"" << o.timestep << "\" gravity=\"0 0 " << -d.g << "\""
    << " integrator=\"" << (o.integrator == MjIntegrator::kEuler ? "Euler"
                            : o.integrator == MjIntegrator::kRk4 ? "RK4" : "implicit") << "\""
    << " cone=\"" << to_string(o.cone) << "\" impratio=\"" << o.impratio << "\""
    << " noslip_iterations=\"" << o.noslip_iterations << "\""
    << " noslip_tolerance=\"" << o.noslip_tolerance << "\""
    << " iterations=\"" << o.solver_iterations << "\" tolerance=\"" << o.solver_tolerance << "\">\n"
    << "    <flag energy=\"enable\"/>\n"
    << "  </option>\n"
    << "  <default>\n"
    << "    <geom condim=\"" << o.condim << "\" friction=\"" << v3(d.mu, mu_spin, mu_roll) << "\""
    << " solref=\"" << o.solref[0] << ' ' << o.solref[1] << "\" solimp=\"" << o.solimp[0] << ' '
    << o.solimp[1] << ' ' << o.solimp[2] << ' ' << o.solimp[3] << ' ' << o.solimp[4] << "\"/>\n"
    << "  </default>\n"
    << "  <worldbody>\n"
    << "    <geom name=\"floor\" type=\"plane\" size=\"0 0 1\"/>\n"
    << "    <body name=\"shell\" pos=\"0 0 " << d.R << "\">\n"
    << "      <freejoint name=\"root\"/>\n"
    << "      <inertial pos=\"0 0 0\" mass=\"" << d.m_s << "\" diaginertia=\"" << v3(I_s, I_s, I_s)
    << "\"/>\n"
    << "      <geom name=\"shell\" type=\"sphere\" size=\"" << d.R << "\"/>\n"
    << "      <body name=\"axle\" pos=\"0 0 0\">\n"
    << "        <inertial pos=\"" << v3(0, d.b, 0) << "\" mass=\"" << d.m_a << "\" diaginertia=\""
    << v3(eps, I_ax, I_ax) << "\"/>\n"
    << "        <geom type=\"capsule\" size=\"" << 0.02 * d.R << "\" fromto=\""
    << v3(-half_L, d.b, 0) << ' ' << v3(half_L, d.b, 0)
    << "\" contype=\"0\" conaffinity=\"0\" group=\"1\"/>\n"
    << "      </body>\n"
    << "      <body name=\"block\" pos=\"0 0 0\">\n"
    << "        <joint name=\"motor\" type=\"hinge\" pos=\"" << v3(0, d.b, 0)
    << "\" axis=\"1 0 0\" damping=\"" << d.motor_damping << "\"/>\n"
    << "        <inertial pos=\"" << v3(d.a, d.b + d.r, 0) << "\" mass=\"" << d.m_b
    << "\" diaginertia=\"" << v3(eps, eps, eps) << "\"/>\n"
    << "        <geom type=\"sphere\" size=\"" << 0.1 * d.R << "\" pos=\"" << v3(d.a, d.b + d.r, 0)
    << "\" contype=\"0\" conaffinity=\"0\" group=\"1\"/>\n"
    << "      </body>\n"
    << "    </body>\n"
    << "  </worldbody>\n"
    << "  <actuator>\n";
  if (model.dc_motor()) {
    x << "    <general name=\"motor\" joint=\"motor\" gear=\"1\" ctrllimited=\"true\""
      << " ctrlrange=\"-1 1\" gaintype=\"fixed\" gainprm=\"" << d.tau_max << "\""
      << " biastype=\"affine\" biasprm=\"0 0 " << -d.tau_max * model.inv_no_load_speed() << "\""
      << " forcelimited=\"true\" forcerange=\"" << -d.tau_max << ' ' << d.tau_max << "\"/>\n";
  } else {
    x << "    <motor name=\"motor\" joint=\"motor\" gear=\"" << d.tau_max << "\""
      << " ctrllimited=\"true\" ctrlrange=\"-1 1\"/>\n";
  }
  x << "  </actuator>\n";
  x << "</mujoco>\n";
  return x.str();
}

mjModel* load_mjcf_string(const std::string& xml) {
  // mjVFS holds 2000 file-name slots of 1000 chars: too large for the stack.
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  const char* name = "fizzy.xml";
  if (mj_makeEmptyFileVFS(vfs.get(), name, static_cast<int>(xml.size())) != 0) {
    throw std::runtime_error("MuJoCo VFS: cannot create the model file");
  }
  const int i = mj_findFileVFS(vfs.get(), name);
  std::memcpy(vfs->filedata[i], xml.data(), xml.size());
  char err[1000] = "";
  mjModel* m = mj_loadXML(name, vfs.get(), err, sizeof(err));
  mj_deleteVFS(vfs.get());
  if (!m) throw std::runtime_error(std::string("MuJoCo could not load the model: ") + err);
  return m;
}

}  // namespace fizzy
