// ringleader._core: the Python -> core conversions the bound classes share (translation only).
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "ringleader/ringleader.hpp"

namespace ringleader_py {

namespace py = pybind11;
using namespace ringleader;

constexpr int kMaxObs = 16;

template <class S>
inline Vec2<S> vec2(const py::handle& h, const char* what) {
  auto a = py::array_t<double, py::array::forcecast>::ensure(h);
  if (!a || a.ndim() != 1 || a.shape(0) != 2)
    throw py::value_error(std::string(what) + ": expected a sequence of 2 numbers");
  const double* d = a.data();
  if (!std::isfinite(d[0]) || !std::isfinite(d[1]))
    throw py::value_error(std::string(what) + ": not finite");
  return Vec2<S>(static_cast<S>(d[0]), static_cast<S>(d[1]));
}

/// A program given as a sequence of (opcode, operand) pairs (ringleader.expr bytecode).
template <class S>
inline Program<S> program(const py::handle& h, const char* what) {
  std::vector<std::int32_t> ops;
  std::vector<S> args;
  for (auto item : h) {
    auto t = py::reinterpret_borrow<py::sequence>(item);
    if (py::len(t) != 2) throw py::value_error(std::string(what) + ": expected (opcode, operand) pairs");
    ops.push_back(t[0].cast<std::int32_t>());
    args.push_back(static_cast<S>(t[1].cast<double>()));
  }
  Program<S> p;
  if (!p.assign(ops.data(), args.data(), static_cast<int>(ops.size())))
    throw py::value_error(std::string(what) + ": invalid program (opcodes, stack depth or length)");
  return p;
}

template <class S>
inline ForceProgram<S> force_program(const py::handle& h, const char* what) {
  ForceProgram<S> f;
  if (h.is_none()) return f;
  auto seq = py::reinterpret_borrow<py::sequence>(h);
  if (py::len(seq) != 2) throw py::value_error(std::string(what) + ": expected two programs (x, y)");
  f.fx = program<S>(seq[0], what);
  f.fy = program<S>(seq[1], what);
  return f;
}

/// The Python keyword of a core parameter's field ("robot.avoidance.ra" -> "ra", "q" -> "charge").
inline std::string keyword(const char* field) {
  const std::string f(field);
  const std::size_t dot = f.rfind('.');
  const std::string k = dot == std::string::npos ? f : f.substr(dot + 1);
  return k == "q" ? "charge" : k;
}

/// The core's one validation of each parameter struct (invalid_parameter()) as a ValueError
/// naming the keyword, the rule and the core's field: "World: ra is out of range: must be > 0
/// and finite (robot.avoidance.ra)".
template <class P>
void check_params(const char* what, const P& p) {
  const char* rule = nullptr;
  if (const char* f = invalid_parameter(p, &rule))
    throw py::value_error(std::string(what) + ": " + keyword(f) + " is out of range: " + rule +
                          " (" + f + ")");
}

inline FieldKind field_kind(const std::string& s) {
  if (s == "rotational") return FieldKind::kRotational;
  if (s == "traditional") return FieldKind::kTraditional;
  throw py::value_error("field: expected 'rotational' or 'traditional', got '" + s + "'");
}

/// One robot's controller parameters from the keyword arguments the classes below share.
inline ControllerParams<double> controller_params(double alpha, double kr, double ks, double charge,
                                           double max_force, double ra, double tau, double r_floor,
                                           double min_distance, const std::string& field,
                                           const py::object& force) {
  ControllerParams<double> p;
  p.formation.alpha = alpha;
  p.formation.kr = kr;
  p.formation.min_distance = min_distance;
  p.ks = ks;
  p.q = charge;
  p.max_force = max_force;
  p.avoidance.ra = ra;
  p.avoidance.tau = tau;
  p.avoidance.r_floor = r_floor;
  p.avoidance.field = field_kind(field);
  if (!force.is_none()) {
    p.mode = DesiredMode::kOwnForce;
    p.own_force = force_program<double>(force, "force");
  }
  return p;
}

/// Obstacles from a float64 (m, 4) array [cx, cy, v1, v2], m <= kMaxObs (Lemma 2 for each).
inline std::vector<Obstacle<double>> obstacles_from(
    const py::array_t<double, py::array::c_style | py::array::forcecast>& a) {
  if (a.ndim() != 2 || a.shape(1) != 4 || a.shape(0) > kMaxObs)
    throw py::value_error("set_obstacles: expected shape (m, 4) [cx, cy, v1, v2], m <= 16");
  std::vector<Obstacle<double>> obs;
  auto r = a.unchecked<2>();
  for (py::ssize_t j = 0; j < a.shape(0); ++j) {
    Obstacle<double> o;
    if (!std::isfinite(r(j, 0)) || !std::isfinite(r(j, 1)) ||
        !o.set({r(j, 0), r(j, 1)}, {r(j, 2), r(j, 3)}))
      throw py::value_error("set_obstacles: row " + std::to_string(j) + " is invalid");
    obs.push_back(o);
  }
  return obs;
}

}  // namespace ringleader_py
