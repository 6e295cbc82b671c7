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
  if (!a) throw py::value_error("set_obstacles: expected an array (m, 4) or a list of dicts");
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

/// The body and the safety filter (RobotParams, onboard.hpp) from a dict (None: the paper's
/// point mass, unfiltered): model ("point" | "unicycle"), lookahead, max_speed, max_turn_rate,
/// wheel_base, max_wheel_speed, min_separation, obstacle_margin, safety_gain. An unknown key or a
/// value the core refuses: ValueError naming it.
inline RobotParams<double> robot_params(const py::handle& h, const char* what) {
  RobotParams<double> r;
  if (h.is_none()) return r;
  if (!py::isinstance<py::dict>(h)) throw py::type_error(std::string(what) + ": robot must be a dict or None");
  const auto d = py::reinterpret_borrow<py::dict>(h);
  static const char* const known[] = {"model", "lookahead", "max_speed", "max_turn_rate",
                                      "wheel_base", "max_wheel_speed", "min_separation",
                                      "obstacle_margin", "safety_gain"};
  for (auto item : d) {
    const std::string k = py::str(item.first);
    bool ok = false;
    for (const char* n : known) ok = ok || k == n;
    if (!ok)
      throw py::value_error(std::string(what) + ": robot has an unknown key '" + k +
                            "' (allowed: model, lookahead, max_speed, max_turn_rate, wheel_base, "
                            "max_wheel_speed, min_separation, obstacle_margin, safety_gain)");
  }
  const auto num = [&](const char* k, double& out) {
    if (!d.contains(k) || d[k].is_none()) return;
    out = d[k].cast<double>();
    if (std::isnan(out)) throw py::value_error(std::string(what) + ": robot." + k + " is NaN");
  };
  if (d.contains("model") && !d["model"].is_none()) {
    const std::string m = py::str(d["model"]);
    if (m == "point") r.model = RobotModel::kPoint;
    else if (m == "unicycle") r.model = RobotModel::kUnicycle;
    else throw py::value_error(std::string(what) + ": robot.model must be 'point' or 'unicycle', got '" + m + "'");
  }
  num("lookahead", r.unicycle.lookahead);
  num("max_speed", r.unicycle.max_speed);
  num("max_turn_rate", r.unicycle.max_turn_rate);
  num("wheel_base", r.unicycle.wheel_base);
  num("max_wheel_speed", r.unicycle.max_wheel_speed);
  num("min_separation", r.safety.min_separation);
  num("obstacle_margin", r.safety.obstacle_margin);
  num("safety_gain", r.safety.gain);
  const char* rule = nullptr;
  if (const char* f = invalid_parameter(r, &rule)) {
    std::string k(f);
    if (k == "safety.gain") k = "safety_gain";
    else if (k.find('.') != std::string::npos) k = k.substr(k.find('.') + 1);
    throw py::value_error(std::string(what) + ": robot." + k + " is out of range: " + rule +
                          " (" + f + ")");
  }
  return r;
}

template <class S>
inline RobotParams<S> robot_params_as(const RobotParams<double>& d) {
  RobotParams<S> r;
  r.model = d.model;
  r.unicycle.lookahead = static_cast<S>(d.unicycle.lookahead);
  r.unicycle.max_speed = static_cast<S>(d.unicycle.max_speed);
  r.unicycle.max_turn_rate = static_cast<S>(d.unicycle.max_turn_rate);
  r.unicycle.wheel_base = static_cast<S>(d.unicycle.wheel_base);
  r.unicycle.max_wheel_speed = static_cast<S>(d.unicycle.max_wheel_speed);
  r.safety.min_separation = static_cast<S>(d.safety.min_separation);
  r.safety.obstacle_margin = static_cast<S>(d.safety.obstacle_margin);
  r.safety.gain = static_cast<S>(d.safety.gain);
  return r;
}

/// The vertices of a polygon: a sequence of [x, y] (at most 16).
template <class S>
inline std::vector<Vec2<S>> polygon_vertices(const py::handle& h, const std::string& what) {
  if (!py::isinstance<py::sequence>(h) || py::isinstance<py::str>(h))
    throw py::value_error(what + ": expected a sequence of [x, y] vertices");
  std::vector<Vec2<S>> v;
  int i = 0;
  for (auto item : py::reinterpret_borrow<py::sequence>(h)) {
    v.push_back(vec2<S>(item, (what + " vertex " + std::to_string(i)).c_str()));
    ++i;
  }
  return v;
}

/// A convex polygon (polygon.hpp), or a ValueError naming what is wrong with it.
template <class S>
inline ConvexPolygon<S> convex_polygon(const py::handle& h, const std::string& what) {
  const std::vector<Vec2<S>> v = polygon_vertices<S>(h, what);
  ConvexPolygon<S> p;
  const PolygonCheck c = p.set(v.data(), static_cast<int>(v.size()));
  if (c != PolygonCheck::kOk) {
    std::string why = polygon_check_name(c);
    if (c == PolygonCheck::kTooMany)
      why = "more than " + std::to_string(ConvexPolygon<S>::kMaxVertices) + " vertices";
    throw py::value_error(what + ": not a valid convex polygon: " + why + " (got " +
                          std::to_string(v.size()) + " vertices)");
  }
  return p;
}

/// One obstacle from a dict: {"center", "half_size"} (a rectangle: Lemma 2), {"polygon":
/// [[x, y], ...]} (convex, either orientation: its minimum-area ellipse; *poly gets the polygon
/// if given), or {"center", "a2", "b2", "angle" (default 0)} (an ellipse A^2 x'^2 + B^2 y'^2 = 1,
/// axes turned by angle rad).
template <class S>
inline Obstacle<S> obstacle_shape(const py::handle& h, const std::string& what,
                                  ConvexPolygon<S>* poly = nullptr) {
  if (!py::isinstance<py::dict>(h)) throw py::value_error(what + ": expected a dict");
  const auto d = py::reinterpret_borrow<py::dict>(h);
  if (d.contains("polygon")) {
    const ConvexPolygon<S> p = convex_polygon<S>(d["polygon"], what + ".polygon");
    const Obstacle<S> o = p.obstacle();
    if (!o.valid()) throw py::value_error(what + ".polygon: its ellipse is degenerate");
    if (poly) *poly = p;
    return o;
  }
  if (d.contains("half_size")) {
    Obstacle<S> o;
    if (!o.set(vec2<S>(d["center"], (what + ".center").c_str()),
               vec2<S>(d["half_size"], (what + ".half_size").c_str())))
      throw py::value_error(what + ".half_size: both must be > 0 and finite");
    return o;
  }
  if (d.contains("a2")) {
    const double angle = d.contains("angle") ? d["angle"].cast<double>() : 0.0;
    const Obstacle<S> o = Obstacle<S>::from_ellipse(
        vec2<S>(d["center"], (what + ".center").c_str()), static_cast<S>(d["a2"].cast<double>()),
        static_cast<S>(d["b2"].cast<double>()), static_cast<S>(angle));
    if (!o.valid()) throw py::value_error(what + ": a2 and b2 must be > 0 and finite, angle finite");
    return o;
  }
  throw py::value_error(what + ": expected keys center + half_size, polygon, or center + a2 + b2");
}

/// Obstacles from a float64 (m, 4) array [cx, cy, v1, v2] (rectangles) or a list of dicts
/// (obstacle_shape()); at most kMaxObs.
inline std::vector<Obstacle<double>> obstacles_any(const py::handle& h) {
  if (py::isinstance<py::list>(h) || py::isinstance<py::tuple>(h)) {
    auto seq = py::reinterpret_borrow<py::sequence>(h);
    if (py::len(seq) == 0) return {};
    if (py::isinstance<py::dict>(seq[0])) {
      if (py::len(seq) > static_cast<std::size_t>(kMaxObs))
        throw py::value_error("set_obstacles: at most " + std::to_string(kMaxObs) + " obstacles");
      std::vector<Obstacle<double>> obs;
      int j = 0;
      for (auto item : seq) obs.push_back(obstacle_shape<double>(item, "obstacles[" + std::to_string(j++) + "]"));
      return obs;
    }
  }
  return obstacles_from(py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(h));
}

}  // namespace ringleader_py
