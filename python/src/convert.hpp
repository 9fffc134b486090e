#pragma once
// Python values <-> the library's inputs. Every user value goes through the same strict
// readers the command line uses (design_from_json, simulation_case_from_json, ...): Python
// objects are first written as JSON, so a wrong type, an unknown key or a non-physical
// value gets the CLI's message, raised as ValueError.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cmath>
#include <string>

#include <nlohmann/json.hpp>

#include "common/error.hpp"
#include "common/field_list.hpp"
#include "common/json_fields.hpp"
#include "controllers/goal_task.hpp"
#include "controllers/vmc.hpp"

namespace fizzy::python {

namespace py = pybind11;

// dict / list / tuple / bool / int / float / str / None and numpy scalars and arrays.
inline nlohmann::json to_json(py::handle h, const std::string& where) {
  if (h.is_none()) return nullptr;
  if (py::isinstance<py::bool_>(h)) return h.cast<bool>();
  if (py::isinstance<py::int_>(h)) {
    // Python ints are unbounded; the readers want numbers, so a huge one becomes a double.
    try {
      return h.cast<long long>();
    } catch (const py::cast_error&) {
      return h.cast<double>();
    }
  }
  if (py::isinstance<py::float_>(h)) return h.cast<double>();
  if (py::isinstance<py::str>(h)) return h.cast<std::string>();
  if (py::isinstance<py::dict>(h)) {
    nlohmann::json j = nlohmann::json::object();
    for (auto [k, v] : py::reinterpret_borrow<py::dict>(h)) {
      if (!py::isinstance<py::str>(k)) {
        throw py::type_error("'" + where + "': keys must be strings, got " +
                             std::string(py::str(py::repr(k))));
      }
      const std::string key = k.cast<std::string>();
      j[key] = to_json(v, json_fields::join(where, key));
    }
    return j;
  }
  if (py::isinstance<py::list>(h) || py::isinstance<py::tuple>(h)) {
    nlohmann::json j = nlohmann::json::array();
    std::size_t i = 0;
    for (py::handle v : h) j.push_back(to_json(v, where + "[" + std::to_string(i++) + "]"));
    return j;
  }
  // numpy scalars and arrays: through their Python equivalents.
  const py::module_ np = py::module_::import("numpy");
  if (py::isinstance(h, np.attr("generic")) || py::isinstance(h, np.attr("ndarray"))) {
    return to_json(h.attr("tolist")(), where);
  }
  throw py::type_error("'" + where + "': cannot use a value of type " +
                       std::string(py::str(h.get_type().attr("__name__"))));
}

inline py::object to_python(const nlohmann::json& j) {
  return py::module_::import("json").attr("loads")(j.dump());
}

// Options structs with a field list (common/field_list.hpp) from keyword arguments, over
// their defaults: unknown names and invalid values raise ValueError naming the field.
template <class Options>
Options options_from(const nlohmann::json& j, const std::string& where) {
  Options o;
  json_fields::fields_from_json(j, where, o);
  std::string why;
  if (!o.IsValid(&why)) throw InputError(where + " options: " + why);
  return o;
}

// Task options (controllers/goal_task.hpp) and VMC gains (controllers/vmc.hpp).
inline TaskOptions task_options_from(const nlohmann::json& j, const std::string& where = "task") {
  return options_from<TaskOptions>(j, where);
}
inline VmcOptions vmc_options_from(const nlohmann::json& j, const std::string& where = "vmc") {
  return options_from<VmcOptions>(j, where);
}

// A float action vector of exactly n finite numbers (shape (n,) or (n, 1)); raises
// ValueError naming `what` otherwise.
inline Eigen::RowVectorXd actions_from(const py::handle& h, long n, const char* what) {
  auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(h);
  if (!a) throw py::value_error(std::string(what) + " must be an array of numbers");
  const bool ok_shape = (a.ndim() == 1 && a.shape(0) == n) ||
                        (a.ndim() == 2 && a.shape(0) == n && a.shape(1) == 1) ||
                        (a.ndim() == 0 && n == 1);
  if (!ok_shape) {
    std::string shape = "(";
    for (py::ssize_t d = 0; d < a.ndim(); ++d) shape += (d ? ", " : "") + std::to_string(a.shape(d));
    shape += a.ndim() == 1 ? ",)" : ")";
    throw py::value_error(std::string(what) + " must have shape (" + std::to_string(n) + ", 1) or (" +
                          std::to_string(n) + ",), got " + shape);
  }
  Eigen::RowVectorXd out(n);
  const double* p = a.data();
  for (long i = 0; i < n; ++i) {
    if (!std::isfinite(p[i])) {
      throw py::value_error(std::string(what) + " must be finite (entry " + std::to_string(i) +
                            " is " + std::to_string(p[i]) + ")");
    }
    out[i] = p[i];
  }
  return out;
}

}  // namespace fizzy::python
