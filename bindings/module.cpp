// ringleader._core: NumPy <-> core translation only; no control logic lives here.
//
// Arrays: positions and vectors are float64 arrays of shape (2,); sample buffers are float64
// C-contiguous (n_samples, n_bodies, 5) with columns x, y, vx, vy, status; ids are int64.
// The hot path (World.run) writes straight into a NumPy buffer: no copy.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "convert.hpp"
#include "ringleader/ringleader.hpp"

namespace py = pybind11;
using namespace ringleader;

namespace {

using namespace ringleader_py;

template <class S>
class PyWorld {
 public:
  using W = Stepper<S, kMaxObs>;

  PyWorld(double mass, double damping, double kd, double alpha, double kr, double max_force,
          double ra, double tau, double kp, double r_floor, double min_distance,
          const std::string& field, bool has_leader, bool leader_fixed, py::object leader_force,
          double dt, py::object robot) {
    WorldParams<S> p;
    p.model = {static_cast<S>(mass), static_cast<S>(damping), static_cast<S>(kd)};
    p.robot.formation.alpha = static_cast<S>(alpha);
    p.robot.formation.kr = static_cast<S>(kr);
    p.robot.formation.min_distance = static_cast<S>(min_distance);
    p.robot.max_force = static_cast<S>(max_force);
    p.robot.avoidance.ra = static_cast<S>(ra);
    p.robot.avoidance.tau = static_cast<S>(tau);
    p.robot.avoidance.r_floor = static_cast<S>(r_floor);
    p.robot.avoidance.field = field_kind(field);
    p.has_leader = has_leader;
    p.leader.fixed = leader_fixed;
    p.leader.kp = static_cast<S>(kp);
    p.leader.program = force_program<S>(leader_force, "leader_force");
    check_params("World", p);
    if (w_.configure(p) != kOk) throw py::value_error("World: the parameters were refused");
    if (w_.set_dt(static_cast<S>(dt)) != kOk) throw py::value_error("World: dt must be > 0");
    if (w_.configure_robot(robot_params_as<S>(robot_params(robot, "World"))) != kOk)
      throw py::value_error("World: robot parameters refused");
    cols_ = w_.unicycle() ? 8 : 5;
  }

  void add_robot(int id, py::handle pos, py::handle vel, double charge, double ks, py::object force,
                 double heading) {
    const bool own = !force.is_none();
    const ForceProgram<S> prog = force_program<S>(force, "force");
    const Vec2<S> v = vec2<S>(vel, "velocity");
    if (w_.unicycle() && !(v.x() == S(0) && v.y() == S(0)))
      throw py::value_error("add_robot: a unicycle starts at rest (velocity must be [0, 0])");
    if (!std::isfinite(heading)) throw py::value_error("add_robot: heading must be finite");
    const Status st = w_.add_robot(id, vec2<S>(pos, "position"), v, static_cast<S>(charge),
                                   static_cast<S>(ks),
                                   own ? DesiredMode::kOwnForce : DesiredMode::kFormation, prog,
                                   static_cast<S>(heading));
    if (st != kOk)
      throw py::value_error("add_robot: id " + std::to_string(id) +
                            " is a duplicate or < 1, or charge/ks is negative");
  }
  void add_polygon(py::handle vertices) {
    if (w_.num_obstacles() >= kMaxObs)
      throw py::value_error("add_polygon: at most " + std::to_string(kMaxObs) + " obstacles");
    const ConvexPolygon<S> p = convex_polygon<S>(vertices, "add_polygon");
    std::vector<Vec2<S>> v;
    for (int i = 0; i < p.size(); ++i) v.push_back(p.vertex(i));
    const PolygonCheck c = w_.add_polygon(v.data(), p.size());
    if (c != PolygonCheck::kOk)
      throw py::value_error(std::string("add_polygon: ") + polygon_check_name(c));
  }
  void add_ellipse(py::handle c, double a2, double b2, double angle) {
    const Obstacle<S> o = Obstacle<S>::from_ellipse(vec2<S>(c, "center"), static_cast<S>(a2),
                                                    static_cast<S>(b2), static_cast<S>(angle));
    if (!o.valid()) throw py::value_error("add_ellipse: a2 and b2 must be > 0 and finite, angle finite");
    if (w_.add_obstacle(o) != kOk)
      throw py::value_error("add_ellipse: at most " + std::to_string(kMaxObs) + " obstacles");
  }
  void remove_robot(int id) {
    if (w_.remove_robot(id) != kOk) throw py::key_error("no robot with id " + std::to_string(id));
  }
  void freeze_robot(int id) {
    if (w_.freeze_robot(id) != kOk) throw py::key_error("no robot with id " + std::to_string(id));
  }
  void add_obstacle(py::handle c, py::handle h) {
    if (w_.add_obstacle(vec2<S>(c, "center"), vec2<S>(h, "half_size")) != kOk)
      throw py::value_error("add_obstacle: half sizes must be > 0 and at most " +
                            std::to_string(kMaxObs) + " obstacles");
  }
  void set_leader(py::handle p, py::handle v) {
    w_.set_leader_state({vec2<S>(p, "position"), vec2<S>(v, "velocity")});
  }

  int n_bodies() const { return w_.size() + (w_.params().has_leader ? 1 : 0); }

  py::array_t<std::int64_t> ids() const {
    py::array_t<std::int64_t> a(n_bodies());
    auto m = a.mutable_unchecked<1>();
    int k = 0;
    if (w_.params().has_leader) m(k++) = 0;
    for (int i = 0; i < w_.size(); ++i) m(k++) = w_.id(i);
    return a;
  }

  /// One sample: per body cols_ numbers: x, y, vx, vy, status, and for a unicycle world theta,
  /// v, omega, with x, y its axle centre and (vx, vy) = v (cos theta, sin theta) (the leader:
  /// theta = v = omega = 0).
  void write_sample(double* row) const {
    const int c = cols_;
    int k = 0;
    if (w_.params().has_leader) {
      const auto& l = w_.leader_state();
      double* r = row + c * k++;
      r[0] = double(l.p.x()); r[1] = double(l.p.y()); r[2] = double(l.v.x()); r[3] = double(l.v.y());
      r[4] = 0.0;
      for (int j = 5; j < c; ++j) r[j] = 0.0;
    }
    for (int i = 0; i < w_.size(); ++i) {
      double* r = row + c * k++;
      if (c == 8) {
        const auto& u = w_.unicycle_state(i);
        const double th = double(u.theta), v = w_.status(i) == RobotStatus::kActive ? double(u.v) : 0.0;
        r[0] = double(u.x); r[1] = double(u.y); r[2] = v * std::cos(th); r[3] = v * std::sin(th);
        r[5] = th; r[6] = v; r[7] = w_.status(i) == RobotStatus::kActive ? double(u.omega) : 0.0;
      } else {
        const auto s = w_.state(i);
        r[0] = double(s.p.x()); r[1] = double(s.p.y()); r[2] = double(s.v.x()); r[3] = double(s.v.y());
      }
      r[4] = double(static_cast<int>(w_.status(i)));
    }
  }

  /// (n_bodies, columns): x, y, vx, vy, status (+ theta, v, omega in a unicycle world) of the
  /// leader (if any) then the robots, now.
  py::array_t<double> snapshot() const {
    py::array_t<double> a({n_bodies(), cols_});
    write_sample(a.mutable_data());
    return a;
  }

  /// Advance n_steps; after every sample_every-th step (counted on the world's global step
  /// number) write a sample. Returns (n_samples, n_bodies, 5) float64; `out`, if given, must be
  /// exactly that (C-contiguous float64), and is filled in place.
  py::array_t<double> run(long long n_steps, long long sample_every, py::object out) {
    if (n_steps < 0 || sample_every < 1) throw py::value_error("run: n_steps >= 0, sample_every >= 1");
    const long long s0 = w_.steps();
    const long long n_samples = (s0 + n_steps) / sample_every - s0 / sample_every;
    const int nb = n_bodies();
    py::array_t<double> buf;
    if (out.is_none()) {
      buf = py::array_t<double>({static_cast<py::ssize_t>(n_samples), static_cast<py::ssize_t>(nb),
                                 static_cast<py::ssize_t>(cols_)});
    } else {
      if (!py::isinstance<py::array_t<double>>(out))
        throw py::type_error("run: out must be a float64 numpy array");
      buf = py::reinterpret_borrow<py::array_t<double>>(out);
      if (buf.ndim() != 3 || buf.shape(0) != n_samples || buf.shape(1) != nb || buf.shape(2) != cols_ ||
          !(buf.flags() & py::array::c_style) || !buf.writeable())
        throw py::value_error("run: out must be a writeable C-contiguous float64 array of shape (" +
                              std::to_string(n_samples) + ", " + std::to_string(nb) + ", " +
                              std::to_string(cols_) + ")");
    }
    double* d = buf.mutable_data();
    {
      py::gil_scoped_release nogil;
      long long k = 0;
      for (long long i = 0; i < n_steps; ++i) {
        w_.step();
        if (w_.steps() % sample_every == 0) write_sample(d + cols_ * nb * k++);
      }
    }
    return buf;
  }

  unsigned step(long long n) {
    Status all = kOk;
    py::gil_scoped_release nogil;
    for (long long i = 0; i < n; ++i) all |= w_.step();
    return all;
  }

  /// Robots' positions (N, 2), a copy.
  py::array_t<double> positions() const {
    py::array_t<double> a({w_.size(), 2});
    auto m = a.mutable_unchecked<2>();
    for (int i = 0; i < w_.size(); ++i) {
      m(i, 0) = double(w_.state(i).p.x());
      m(i, 1) = double(w_.state(i).p.y());
    }
    return a;
  }
  py::array_t<double> forces() const {
    py::array_t<double> a({w_.size(), 2});
    auto m = a.mutable_unchecked<2>();
    for (int i = 0; i < w_.size(); ++i) {
      m(i, 0) = double(w_.force(i).x());
      m(i, 1) = double(w_.force(i).y());
    }
    return a;
  }

  py::dict stats() const {
    py::dict d;
    d["min_pair_distance"] = double(w_.min_pair_distance());
    py::list c;
    for (int j = 0; j < w_.num_obstacles(); ++j) c.append(double(w_.min_clearance(j)));
    d["min_clearance"] = c;
    d["inside_ellipse_steps"] = w_.inside_ellipse_steps();
    d["nonfinite_steps"] = w_.nonfinite_steps();
    d["saturated_steps"] = w_.saturated_steps();
    d["coincident_steps"] = w_.coincident_steps();
    d["safety_active_steps"] = w_.safety_active_steps();
    d["safety_infeasible_steps"] = w_.safety_infeasible_steps();
    // per robot (every id ever added): {id: {"active": robot-steps, "infeasible": robot-steps}}
    py::dict by;
    for (int k = 0; k < w_.num_safety_counts(); ++k) {
      const auto& c = w_.safety_count(k);
      py::dict e;
      e["active"] = c.active;
      e["infeasible"] = c.infeasible;
      by[py::int_(c.id)] = e;
    }
    d["safety_by_robot"] = by;
    return d;
  }

  /// Latched sense per robot and obstacle, (N, n_obstacles) int8: 1 cw, -1 ccw, 0 none.
  py::array_t<std::int8_t> rotations() const {
    py::array_t<std::int8_t> a({w_.size(), w_.num_obstacles()});
    auto m = a.mutable_unchecked<2>();
    for (int i = 0; i < w_.size(); ++i)
      for (int j = 0; j < w_.num_obstacles(); ++j)
        m(i, j) = static_cast<std::int8_t>(w_.controller(i).rotation(j));
    return a;
  }

  W w_;
  int cols_ = 5;
};

template <class S>
void bind_world(py::module_& m, const char* name) {
  using PW = PyWorld<S>;
  py::class_<PW>(m, name, "The centralized N-robot stepper (structure of arrays, all pairs).")
      .def(py::init<double, double, double, double, double, double, double, double, double, double,
                    double, const std::string&, bool, bool, py::object, double, py::object>(),
           py::kw_only(), py::arg("mass") = 1.0, py::arg("damping") = 1.0, py::arg("kd") = 9.0,
           py::arg("alpha") = 3.0, py::arg("kr") = 10.0, py::arg("max_force") = 0.0,
           py::arg("ra") = 1.0, py::arg("tau") = 4.0, py::arg("kp") = 0.0,
           py::arg("r_floor") = 1e-2, py::arg("min_distance") = 1e-3,
           py::arg("field") = "rotational", py::arg("has_leader") = true,
           py::arg("leader_fixed") = false, py::arg("leader_force") = py::none(),
           py::arg("dt") = 1e-3, py::arg("robot") = py::none())
      .def("add_robot", &PW::add_robot, py::arg("id"), py::arg("position"),
           py::arg("velocity") = std::vector<double>{0.0, 0.0}, py::arg("charge") = 10.0,
           py::arg("ks") = 100.0, py::arg("force") = py::none(), py::arg("heading") = 0.0,
           "A robot; in a unicycle world `position` is its axle centre, `heading` its heading "
           "(rad), and it starts at rest.")
      .def("add_polygon", &PW::add_polygon, py::arg("vertices"),
           "A convex polygon obstacle ([[x, y], ...], either orientation): its minimum-area "
           "ellipse in the field, its own distance in stats()['min_clearance'].")
      .def("add_ellipse", &PW::add_ellipse, py::arg("center"), py::arg("a2"), py::arg("b2"),
           py::arg("angle") = 0.0)
      .def_property_readonly("columns", [](const PW& w) { return w.cols_; },
                             "numbers per body in a sample: 5, or 8 in a unicycle world")
      .def("remove_robot", &PW::remove_robot, py::arg("id"))
      .def("freeze_robot", &PW::freeze_robot, py::arg("id"))
      .def("add_obstacle", &PW::add_obstacle, py::arg("center"), py::arg("half_size"))
      .def("set_leader", &PW::set_leader, py::arg("position"),
           py::arg("velocity") = std::vector<double>{0.0, 0.0})
      .def("ids", &PW::ids)
      .def("snapshot", &PW::snapshot)
      .def("run", &PW::run, py::arg("n_steps"), py::arg("sample_every"), py::arg("out") = py::none())
      .def("step", &PW::step, py::arg("n") = 1)
      .def("positions", &PW::positions)
      .def("forces", &PW::forces)
      .def("rotations", &PW::rotations)
      .def("stats", &PW::stats)
      .def("reset_stats", [](PW& w) { w.w_.reset_stats(); })
      .def("set_held_knowledge", [](PW& w, int period_steps) {
             if (w.w_.set_held_knowledge(period_steps) != kOk)
               throw py::value_error("set_held_knowledge: period_steps must be >= 0 (0: fresh)");
           }, py::arg("period_steps"),
           "What each robot knows of the others: 0 = every state, every step; P >= 1 = the "
           "others' states said at the previous control tick (every P steps), its own fresh, "
           "each robot with its own leader copy (docs/design.md, \"Held knowledge\").")
      .def_property_readonly("held_knowledge", [](const PW& w) { return w.w_.held_knowledge(); })
      .def("leader_copies", [](const PW& w) {
             py::array_t<double> a({w.w_.size(), 4});
             auto m = a.mutable_unchecked<2>();
             for (int i = 0; i < w.w_.size(); ++i) {
               const auto& l = w.w_.leader_copy(i);
               m(i, 0) = double(l.p.x()); m(i, 1) = double(l.p.y());
               m(i, 2) = double(l.v.x()); m(i, 3) = double(l.v.y());
             }
             return a;
           }, "(N, 4) float64: each robot's leader copy x, y, vx, vy (the leader itself, for each, "
              "with fresh knowledge)")
      .def("sum_repulsion", [](PW& w, int repeat) {
             py::gil_scoped_release nogil;
             for (int i = 0; i < repeat; ++i) w.w_.sum_repulsion();
           }, py::arg("repeat") = 1)
      .def_property_readonly("time", [](const PW& w) { return double(w.w_.time()); })
      .def_property_readonly("steps", [](const PW& w) { return w.w_.steps(); })
      .def_property_readonly("size", [](const PW& w) { return w.w_.size(); })
      .def_property_readonly("n_bodies", &PW::n_bodies)
      .def_property_readonly("dt", [](const PW& w) { return double(w.w_.dt()); });
}

/// One robot's controller, as a robot process runs it (double precision).
class PyController {
 public:
  PyController(double alpha, double kr, double ks, double charge, double max_force, double ra,
               double tau, double r_floor, double min_distance, const std::string& field,
               py::object force) {
    const ControllerParams<double> p = controller_params(alpha, kr, ks, charge, max_force, ra,
                                                         tau, r_floor, min_distance, field, force);
    check_params("Controller", p);
    if (c_.set_params(p) != kOk) throw py::value_error("Controller: the parameters were refused");
  }

  void set_obstacles(py::array_t<double, py::array::c_style | py::array::forcecast> a) {
    obs_ = obstacles_from(a);
    c_.reset();
  }

  /// neighbours: (n, 3) float64 [x, y, q]. Returns (force (2,), status flags).
  std::pair<py::array_t<double>, unsigned> update(py::handle p, py::handle v, double t,
                                                  py::handle leader,
                                                  py::array_t<double, py::array::c_style> nb) {
    if (nb.ndim() != 2 || (nb.shape(0) > 0 && nb.shape(1) != 3))
      throw py::value_error("update: neighbours must be float64 of shape (n, 3) [x, y, q]");
    BodyState<double> s{vec2<double>(p, "position"), vec2<double>(v, "velocity")};
    auto la = py::array_t<double, py::array::forcecast>::ensure(leader);
    if (!la || la.ndim() != 1 || la.shape(0) != 2) throw py::value_error("leader: 2 numbers");
    const Vec2<double> lp(la.data()[0], la.data()[1]);
    static_assert(sizeof(Neighbour<double>) == 3 * sizeof(double) ||
                  sizeof(Neighbour<double>) == 4 * sizeof(double), "layout");
    buf_.resize(static_cast<std::size_t>(nb.shape(0)));
    auto r = nb.unchecked<2>();
    for (py::ssize_t i = 0; i < nb.shape(0); ++i) buf_[static_cast<std::size_t>(i)] = {{r(i, 0), r(i, 1)}, r(i, 2)};
    const Status st = c_.update(s, t, lp, buf_.data(), static_cast<int>(buf_.size()), obs_.data(),
                                static_cast<int>(obs_.size()));
    py::array_t<double> f(2);
    f.mutable_data()[0] = c_.force().x();
    f.mutable_data()[1] = c_.force().y();
    return {f, st};
  }

  Controller<double, kMaxObs> c_;
  std::vector<Obstacle<double>> obs_;
  std::vector<Neighbour<double>> buf_;
};

/// One robot's onboard loop (double precision): what `ringleader agent` runs.
class PyOnboard {
 public:
  static constexpr int kMaxNb = 256;
  using O = Onboard<double, kMaxNb, kMaxObs>;

  PyOnboard(double mass, double damping, double kd, double alpha, double kr, double ks,
            double charge, double max_force, double ra, double tau, double kp, double r_floor,
            double min_distance, const std::string& field, py::object force, bool has_leader,
            bool leader_fixed, py::object leader_force, double dt) {
    const ControllerParams<double> p = controller_params(alpha, kr, ks, charge, max_force, ra,
                                                         tau, r_floor, min_distance, field, force);
    LeaderParams<double> lp;
    lp.program = force_program<double>(leader_force, "leader_force");
    lp.fixed = leader_fixed;
    lp.kp = kp;
    const BodyModel<double> model{mass, damping, kd};
    check_params("Onboard", p);
    check_params("Onboard", model);
    check_params("Onboard", lp);
    if (!(dt > 0.0 && std::isfinite(dt))) throw py::value_error("Onboard: dt must be > 0 and finite");
    if (o_.configure(p, model, lp, has_leader, dt) != kOk)
      throw py::value_error("Onboard: the parameters were refused");
  }

  void set_state(py::handle p, py::handle v) {
    o_.set_state({vec2<double>(p, "position"), vec2<double>(v, "velocity")});
  }
  void set_leader(py::handle p, py::handle v) {
    o_.set_leader({vec2<double>(p, "position"), vec2<double>(v, "velocity")});
  }
  static py::array_t<double> four(const BodyState<double>& s) {
    py::array_t<double> a(4);
    double* d = a.mutable_data();
    d[0] = s.p.x(); d[1] = s.p.y(); d[2] = s.v.x(); d[3] = s.v.y();
    return a;
  }
  void set_obstacles(py::array_t<double, py::array::c_style | py::array::forcecast> a) {
    const std::vector<Obstacle<double>> obs = obstacles_from(a);
    o_.set_obstacles(obs.data(), static_cast<int>(obs.size()));
  }
  /// neighbours: float64 (n, 5) [x, y, q, r_min, active]; rows with NaN/Inf are dropped.
  unsigned set_neighbours(py::array_t<double, py::array::c_style> nb) {
    if (nb.ndim() != 2 || nb.shape(1) != 5)
      throw py::value_error("set_neighbours: expected float64 of shape (n, 5) [x, y, q, r_min, active]");
    const auto n = static_cast<int>(std::min<py::ssize_t>(nb.shape(0), kMaxNb));
    auto r = nb.unchecked<2>();
    for (int i = 0; i < n; ++i) {
      nbuf_[static_cast<std::size_t>(i)] = {{r(i, 0), r(i, 1)}, r(i, 2)};
      rbuf_[static_cast<std::size_t>(i)] = r(i, 3);
      abuf_[static_cast<std::size_t>(i)] = r(i, 4) != 0.0;
    }
    Status st = o_.set_neighbours(nbuf_.data(), rbuf_.data(), abuf_.data(), n);
    if (nb.shape(0) > kMaxNb) st |= kCapacityExceeded;
    return st;
  }
  unsigned advance(int n_sub, double t0) {
    if (n_sub < 0) throw py::value_error("advance: n_sub >= 0");
    return o_.advance(n_sub, t0);
  }

  O o_;
  std::array<Neighbour<double>, kMaxNb> nbuf_{};
  std::array<double, kMaxNb> rbuf_{};
  std::array<bool, kMaxNb> abuf_{};
};

}  // namespace

void bind_peers(py::module_& m);  // peers.cpp
void bind_node(py::module_& m);   // node.cpp
void bind_csv(py::module_& m);    // csv.cpp
void bind_json(py::module_& m);   // json.cpp
void bind_mcap(py::module_& m);   // mcap.cpp

PYBIND11_MODULE(_core, m) {
  m.doc() = "ringleader core (C++17/Eigen): the control law of Rezaee & Abdollahi (2014).";
  bind_world<double>(m, "World");
  bind_world<float>(m, "WorldF32");

  py::class_<PyController>(m, "Controller", "One robot's controller (double precision).")
      .def(py::init<double, double, double, double, double, double, double, double, double,
                    const std::string&, py::object>(),
           py::kw_only(), py::arg("alpha") = 3.0, py::arg("kr") = 10.0, py::arg("ks") = 100.0,
           py::arg("charge") = 10.0, py::arg("max_force") = 0.0, py::arg("ra") = 1.0,
           py::arg("tau") = 4.0, py::arg("r_floor") = 1e-2, py::arg("min_distance") = 1e-3,
           py::arg("field") = "rotational", py::arg("force") = py::none())
      .def("set_obstacles", &PyController::set_obstacles, py::arg("obstacles"))
      .def("update", &PyController::update, py::arg("position"), py::arg("velocity"), py::arg("t"),
           py::arg("leader"), py::arg("neighbours"))
      .def("reset", [](PyController& c) { c.c_.reset(); })
      .def("rotation", [](const PyController& c, int j) { return static_cast<int>(c.c_.rotation(j)); })
      .def_property_readonly("inside_active_region",
                             [](const PyController& c) { return c.c_.inside_active_region(); });

  py::class_<PyOnboard>(m, "Onboard",
                        "One robot's onboard loop: own dynamics, controller, leader copy.")
      .def(py::init<double, double, double, double, double, double, double, double, double,
                    double, double, double, double, const std::string&, py::object, bool, bool,
                    py::object, double>(),
           py::kw_only(), py::arg("mass") = 1.0, py::arg("damping") = 1.0, py::arg("kd") = 9.0,
           py::arg("alpha") = 3.0, py::arg("kr") = 10.0, py::arg("ks") = 100.0,
           py::arg("charge") = 10.0, py::arg("max_force") = 0.0, py::arg("ra") = 1.0,
           py::arg("tau") = 4.0, py::arg("kp") = 0.0, py::arg("r_floor") = 1e-2,
           py::arg("min_distance") = 1e-3, py::arg("field") = "rotational",
           py::arg("force") = py::none(), py::arg("has_leader") = true,
           py::arg("leader_fixed") = false, py::arg("leader_force") = py::none(),
           py::arg("dt") = 1e-3)
      .def("set_state", &PyOnboard::set_state, py::arg("position"), py::arg("velocity"))
      .def("set_leader", &PyOnboard::set_leader, py::arg("position"), py::arg("velocity"))
      .def("set_obstacles", &PyOnboard::set_obstacles, py::arg("obstacles"))
      .def("set_neighbours", &PyOnboard::set_neighbours, py::arg("neighbours"))
      .def("advance", &PyOnboard::advance, py::arg("n_sub"), py::arg("t0"))
      .def("set_frozen", [](PyOnboard& o, bool f) { o.o_.set_frozen(f); }, py::arg("frozen"))
      .def("reset", [](PyOnboard& o) { o.o_.reset(); })
      .def_property_readonly("frozen", [](const PyOnboard& o) { return o.o_.frozen(); })
      .def_property_readonly("state", [](const PyOnboard& o) { return PyOnboard::four(o.o_.state()); },
                             "(4,) float64: x, y, vx, vy")
      .def_property_readonly("leader", [](const PyOnboard& o) { return PyOnboard::four(o.o_.leader()); },
                             "(4,) float64: this robot's copy of the leader")
      .def_property_readonly("force", [](const PyOnboard& o) {
             py::array_t<double> a(2);
             a.mutable_data()[0] = o.o_.controller().force().x();
             a.mutable_data()[1] = o.o_.controller().force().y();
             return a;
           })
      .def_property_readonly("state4", [](const PyOnboard& o) {
             const auto& b = o.o_.state();
             return py::make_tuple(b.p.x(), b.p.y(), b.v.x(), b.v.y());
           }, "(x, y, vx, vy) as a tuple of floats (cheaper than state in a loop)")
      .def_property_readonly("leader4", [](const PyOnboard& o) {
             const auto& b = o.o_.leader();
             return py::make_tuple(b.p.x(), b.p.y(), b.v.x(), b.v.y());
           }, "this robot's leader copy (x, y, vx, vy) as a tuple of floats")
      .def_property_readonly("obstacle_radius", [](const PyOnboard& o) { return o.o_.own_obstacle_radius(); })
      .def_property_readonly("num_neighbours", [](const PyOnboard& o) { return o.o_.num_neighbours(); });

  m.def("ellipse_of_rectangle", [](py::handle c, py::handle h) {
          Obstacle<double> o;
          if (!o.set(vec2<double>(c, "center"), vec2<double>(h, "half_size")))
            throw py::value_error("half_size must be > 0");
          return std::make_pair(o.a2(), o.b2());
        }, py::arg("center"), py::arg("half_size"),
        "Lemma 2: (A^2, B^2) = (1/(2 v1^2), 1/(2 v2^2)).");

  m.def("polygon_ellipse", [](py::handle vertices) {
          const ConvexPolygon<double> p = convex_polygon<double>(vertices, "polygon");
          const EllipseFit f = p.min_area_ellipse();
          const Obstacle<double> o = ConvexPolygon<double>::obstacle_of(f);
          py::dict d;
          d["center"] = py::make_tuple(f.c.x(), f.c.y());
          d["E"] = py::make_tuple(py::make_tuple(f.E(0, 0), f.E(0, 1)), py::make_tuple(f.E(1, 0), f.E(1, 1)));
          d["a2"] = o.a2();
          d["b2"] = o.b2();
          d["angle"] = std::atan2(o.sin_angle(), o.cos_angle());
          d["area"] = f.area();
          d["iterations"] = f.iterations;
          d["converged"] = f.converged;
          return d;
        }, py::arg("vertices"),
        "The minimum-area ellipse (p - c)^T E (p - c) <= 1 of a convex polygon (polygon.hpp): "
        "center, E, the field's a2, b2 and angle (rad), area, iterations, converged. A polygon "
        "that is not convex, or degenerate: ValueError naming why.");
  m.def("polygon_clearance", [](py::handle vertices, py::handle p) {
          const ConvexPolygon<double> poly = convex_polygon<double>(vertices, "polygon");
          return poly.clearance(vec2<double>(p, "point"));
        }, py::arg("vertices"), py::arg("point"), "Distance from a point to a convex polygon (0 inside).");
  m.def("obstacle_level", [](py::handle shape, py::handle p) {
          const Obstacle<double> o = obstacle_shape<double>(shape, "obstacle");
          return o.level(vec2<double>(p, "point"));
        }, py::arg("obstacle"), py::arg("point"),
        "A^2 dx'^2 + B^2 dy'^2 at a point of an obstacle dict (<= 1: on or inside its ellipse).");

  py::dict flags;
  flags["inside_ellipse"] = static_cast<unsigned>(kInsideEllipse);
  flags["nonfinite_input"] = static_cast<unsigned>(kNonFiniteInput);
  flags["expression_nonfinite"] = static_cast<unsigned>(kExpressionNonFinite);
  flags["saturated"] = static_cast<unsigned>(kSaturated);
  flags["at_centre"] = static_cast<unsigned>(kAtCentre);
  flags["coincident"] = static_cast<unsigned>(kCoincident);
  flags["capacity_exceeded"] = static_cast<unsigned>(kCapacityExceeded);
  flags["nonfinite_output"] = static_cast<unsigned>(kNonFiniteOutput);
  flags["invalid_argument"] = static_cast<unsigned>(kInvalidArgument);
  flags["peer_rejected"] = static_cast<unsigned>(kPeerRejected);
  flags["leader_outlier"] = static_cast<unsigned>(kLeaderOutlier);
  flags["awaiting_leader"] = static_cast<unsigned>(kAwaitingLeader);
  flags["safety_active"] = static_cast<unsigned>(kSafetyActive);
  flags["safety_infeasible"] = static_cast<unsigned>(kSafetyInfeasible);
  m.attr("STATUS_FLAGS") = flags;
  bind_peers(m);
  bind_node(m);
  bind_csv(m);
  bind_json(m);
  bind_mcap(m);
  // the kernel the all-pairs sum runs on this CPU (chosen at run time: charges.hpp)
  m.attr("PAIRS_KERNEL") = ringleader::pairs_kernel();
}
