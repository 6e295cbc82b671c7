// ringleader._core.Node: Python <-> ringleader/node.hpp translation only. One call takes in a
// whole tick's messages (the relay batches and the direct state messages), one call ticks.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <memory>
#include <string>

#include "convert.hpp"
#include "peers_py.hpp"
#include "ringleader/node.hpp"

namespace py = pybind11;
using namespace ringleader;
using namespace ringleader_py;

namespace {

constexpr int kHistoryCapacity = 1024;
using N = Node<double, kPeerCapacity, kMaxObs, kHistoryCapacity>;

double finite_arg(const py::dict& d, const char* key, double dflt) {
  if (!d.contains(key) || d[key].is_none()) return dflt;
  const double v = d[key].cast<double>();
  if (std::isnan(v)) throw py::value_error(std::string("Node: ") + key + " is NaN");
  return v;
}

class PyNode {
 public:
  PyNode(int id, std::uint32_t incarnation, double mass, double damping, double kd, double alpha,
         double kr, double ks, double charge, double max_force, double ra, double tau, double kp,
         double r_floor, double min_distance, const std::string& field, py::object force,
         bool has_leader, bool leader_fixed, py::object leader_force, double dt, double period,
         double silent_timeout, double consensus, int max_id, int max_peers,
         const py::dict& bounds, const std::vector<int>& outside, py::object robot,
         int state_version)
      : n_(std::make_unique<N>()), self_(id) {
    NodeParams<double> p;
    p.id = id;
    p.incarnation = incarnation;
    p.controller = controller_params(alpha, kr, ks, charge, max_force, ra, tau, r_floor,
                                     min_distance, field, force);
    p.model = {mass, damping, kd};
    p.leader.program = force_program<double>(leader_force, "leader_force");
    p.leader.fixed = leader_fixed;
    p.leader.kp = kp;
    p.has_leader = has_leader;
    p.dt = dt;
    p.period = period;
    p.silent_timeout = silent_timeout;
    p.consensus = consensus;
    p.max_id = max_id;
    p.max_peers = max_peers;
    PlausibilityBounds& b = p.bounds;
    b.cx = finite_arg(bounds, "cx", b.cx);
    b.cy = finite_arg(bounds, "cy", b.cy);
    b.extent = finite_arg(bounds, "extent", b.extent);
    b.max_speed = finite_arg(bounds, "max_speed", b.max_speed);
    b.max_charge = finite_arg(bounds, "max_charge", b.max_charge);
    b.stamp_tolerance = finite_arg(bounds, "stamp_tolerance", b.stamp_tolerance);
    b.leader_tolerance = finite_arg(bounds, "leader_tolerance", b.leader_tolerance);
    if (outside.size() > static_cast<std::size_t>(kMaxOutside))
      throw py::value_error("Node: at most " + std::to_string(kMaxOutside) +
                            " robots outside the formation (own force)");
    for (std::size_t i = 0; i < outside.size(); ++i) {
      if (outside[i] < 1 || outside[i] > 65535) throw py::value_error("Node: outside ids 1..65535");
      p.outside[i] = static_cast<std::uint16_t>(outside[i]);
    }
    p.n_outside = static_cast<int>(outside.size());
    p.robot = robot_params(robot, "Node");
    if (state_version != 0 && state_version != 1)
      throw py::value_error("Node: state_version must be 0 (by the body) or 1 (v1 always)");
    p.state_version = state_version;
    check_params("Node", p.controller);
    check_params("Node", p.model);
    check_params("Node", p.leader);
    if (n_->configure(p) != kOk)
      throw py::value_error("Node: a parameter is out of range (id 1..max_id <= 65535, dt > 0, "
                            "period a whole number of dt, silent_timeout > 0, consensus 0..1, "
                            "bounds > 0, and the controller's and body's parameters)");
  }

  void set_obstacles(py::handle a) {
    const std::vector<Obstacle<double>> obs = obstacles_any(a);
    n_->set_obstacles(obs.data(), static_cast<int>(obs.size()));
  }

  void start(py::handle pos, py::handle vel, py::handle lpos, py::handle lvel, bool joining,
             double heading) {
    const BodyState<double> lead{vec2<double>(lpos, "leader position"),
                                 vec2<double>(lvel, "leader velocity")};
    if (n_->loop().unicycle()) {
      const Vec2<double> v = vec2<double>(vel, "velocity");
      if (!(v.x() == 0.0 && v.y() == 0.0))
        throw py::value_error("start: a unicycle starts at rest (velocity must be [0, 0])");
      if (!std::isfinite(heading)) throw py::value_error("start: heading must be finite");
      n_->start(vec2<double>(pos, "position"), heading, lead, joining);
    } else {
      n_->start({vec2<double>(pos, "position"), vec2<double>(vel, "velocity")}, lead, joining);
    }
  }

  int receive(py::buffer payload, int key_id, double now) {
    py::buffer_info b = payload.request();
    return static_cast<int>(n_->receive(static_cast<const unsigned char*>(b.ptr),
                                        static_cast<std::size_t>(b.size * b.itemsize), key_id, now));
  }

  /// A tick's arrivals: relay batches (bytes) and direct state messages ((key id or None,
  /// bytes)). Returns (batches, malformed batches).
  py::tuple take(const py::list& batches, const py::list& states, double now) {
    n_->begin_batches();
    int nb = 0, bad = 0;
    for (py::handle h : batches) {
      char* p = nullptr;
      Py_ssize_t len = 0;
      ++nb;
      if (!PyBytes_Check(h.ptr()) || PyBytes_AsStringAndSize(h.ptr(), &p, &len) != 0) {
        PyErr_Clear();
        ++bad;
        continue;
      }
      if (n_->receive_batch(reinterpret_cast<const unsigned char*>(p),
                            static_cast<std::size_t>(len), now) < 0)
        ++bad;
    }
    for (py::handle h : states) {
      PyObject* t = h.ptr();
      if (!PyTuple_Check(t) || PyTuple_GET_SIZE(t) != 2) continue;
      PyObject* key = PyTuple_GET_ITEM(t, 0);
      PyObject* pay = PyTuple_GET_ITEM(t, 1);
      char* p = nullptr;
      Py_ssize_t len = 0;
      if (!PyBytes_Check(pay) || PyBytes_AsStringAndSize(pay, &p, &len) != 0) {
        PyErr_Clear();
        continue;
      }
      int kid = 0;  // a key naming no robot: spoofed
      if (key != Py_None) {
        const long v = PyLong_AsLong(key);
        if (v == -1 && PyErr_Occurred()) {
          PyErr_Clear();
        } else {
          kid = (v >= 1 && v <= 65535) ? static_cast<int>(v) : 0;
        }
      }
      if (kid == self_) continue;  // our own message (a shared list): not for us
      n_->receive(reinterpret_cast<const unsigned char*>(p), static_cast<std::size_t>(len), kid,
                  now);
    }
    return py::make_tuple(nb, bad);
  }

  py::tuple tick(double now, bool advance, double wall) {
    unsigned char out[wire::kMaxStateSize];
    const Status st = n_->tick(now, advance, wall, out);
    return py::make_tuple(py::bytes(reinterpret_cast<const char*>(out), n_->message_size()),
                          static_cast<unsigned>(st));
  }

  py::dict stats() const {
    const auto& s = n_->stats();
    py::dict d, hist;
    for (int i = 0; i < N::kAgeBins; ++i) {
      const auto c = s.age_hist[static_cast<std::size_t>(i)];
      if (c) hist[py::str(std::to_string(i + N::kAgeMin))] = c;
    }
    d["ticks"] = s.ticks;
    d["leader_outliers"] = s.leader_outliers;
    d["leader_updates"] = s.leader_updates;
    d["age_samples"] = s.age_samples;
    d["age_periods"] = hist;
    d["age_p50_periods"] = n_->age_percentile(0.5);
    d["age_p99_periods"] = n_->age_percentile(0.99);
    d["status_flags"] = static_cast<unsigned>(s.flags);
    return d;
  }

  static py::tuple four(const BodyState<double>& b) {
    return py::make_tuple(b.p.x(), b.p.y(), b.v.x(), b.v.y());
  }

  std::unique_ptr<N> n_;  // ~300 KB: on the heap, not in the Python object
  int self_;
};

}  // namespace

void bind_node(py::module_& m) {
  py::class_<PyNode>(m, "Node",
                     "One robot node (ringleader/node.hpp): bytes in, force and state message "
                     "out. Parameters as Onboard's, plus the node's (docs/protocol.md).")
      .def(py::init<int, std::uint32_t, double, double, double, double, double, double, double,
                    double, double, double, double, double, double, const std::string&,
                    py::object, bool, bool, py::object, double, double, double, double, int,
                    int, const py::dict&, const std::vector<int>&, py::object, int>(),
           py::kw_only(), py::arg("id"), py::arg("incarnation") = 1, py::arg("mass") = 1.0,
           py::arg("damping") = 1.0, py::arg("kd") = 9.0, py::arg("alpha") = 3.0,
           py::arg("kr") = 10.0, py::arg("ks") = 100.0, py::arg("charge") = 10.0,
           py::arg("max_force") = 0.0, py::arg("ra") = 1.0, py::arg("tau") = 4.0,
           py::arg("kp") = 0.0, py::arg("r_floor") = 1e-2, py::arg("min_distance") = 1e-3,
           py::arg("field") = "rotational", py::arg("force") = py::none(),
           py::arg("has_leader") = true, py::arg("leader_fixed") = false,
           py::arg("leader_force") = py::none(), py::arg("dt") = 1e-3, py::arg("period") = 0.02,
           py::arg("silent_timeout") = 1.0, py::arg("consensus") = 0.1,
           py::arg("max_id") = 65535, py::arg("max_peers") = 0, py::arg("bounds") = py::dict(),
           py::arg("outside") = std::vector<int>{}, py::arg("robot") = py::none(),
           py::arg("state_version") = 0)
      .def("set_obstacles", &PyNode::set_obstacles, py::arg("obstacles"),
           "A float64 (m, 4) array [cx, cy, v1, v2] of rectangles, or a list of dicts: "
           "{center, half_size}, {polygon: [[x, y], ...]} (convex), {center, a2, b2, angle}.")
      .def("start", &PyNode::start, py::arg("position"), py::arg("velocity"),
           py::arg("leader_position"), py::arg("leader_velocity"), py::arg("joining") = false,
           py::arg("heading") = 0.0,
           "Where it starts; a unicycle (robot model) at rest with its axle centre at "
           "`position` and heading `heading` (rad).")
      .def("reset", [](PyNode& n) { n.n_->reset(); })
      .def("receive", &PyNode::receive, py::arg("payload"), py::arg("key_id"), py::arg("now"),
           "One state message that arrived on robot key_id's key (-1: no key check, 0: a key "
           "naming no robot); the verdict code (0 accepted, see VERDICTS).")
      .def("take", &PyNode::take, py::arg("batches"), py::arg("states"), py::arg("now"),
           "A tick's arrivals in one call: relay batches (list of bytes) and direct messages "
           "(list of (key id or None, bytes); those on our own key are skipped). Returns "
           "(batches, malformed batches).")
      .def("presence", [](PyNode& n, int id, bool alive, double now) {
             const bool was = n.n_->table().peer(id) != nullptr && n.n_->table().peer(id)->live;
             n.n_->presence(id, alive, now);
             const bool is = n.n_->table().peer(id) != nullptr && n.n_->table().peer(id)->live;
             return was && !is;
           }, py::arg("id"), py::arg("alive"), py::arg("now"),
           "A liveliness change; True if it made the robot forget that peer.")
      .def("tick", &PyNode::tick, py::arg("now"), py::arg("advance") = true,
           py::arg("wall") = 0.0, "(state message bytes, status flags) of one control tick")
      .def("lagging", [](const PyNode& n, double now, double max_age, double window) {
             return n.n_->lagging(now, max_age, window);
           }, py::arg("now"), py::arg("max_age"), py::arg("window"))
      .def("set_frozen", [](PyNode& n, bool f) { n.n_->set_frozen(f); }, py::arg("frozen"))
      .def("leave", [](PyNode& n) { n.n_->leave(); })
      .def("stand_still", [](PyNode& n) { n.n_->stand_still(); })
      .def("catch_up_leader", [](PyNode& n, double t) { n.n_->catch_up_leader(t); }, py::arg("t"))
      .def("fresh", [](const PyNode& n, double now) { return table_fresh(n.n_->table(), now); },
           py::arg("now"), "the peers known now, as PeerTable.fresh")
      .def("counters", [](const PyNode& n) { return table_counters(n.n_->table()); })
      .def("peers", [](const PyNode& n) { return table_peers(n.n_->table()); })
      .def("forgotten", [](const PyNode& n) { return table_forgotten(n.n_->table()); })
      .def("stats", &PyNode::stats)
      .def_property_readonly("state4", [](const PyNode& n) { return PyNode::four(n.n_->state()); })
      .def_property_readonly("leader4", [](const PyNode& n) { return PyNode::four(n.n_->leader()); })
      .def_property_readonly("unicycle", [](const PyNode& n) { return n.n_->loop().unicycle(); })
      .def_property_readonly("pose", [](const PyNode& n) {
             const auto& u = n.n_->loop().unicycle_state();
             return py::make_tuple(u.x, u.y, u.theta, u.v, u.omega);
           }, "a unicycle's (axle x, axle y, heading, v, omega) (all 0 for a point mass)")
      .def_property_readonly("force", [](const PyNode& n) {
             return py::make_tuple(n.n_->force().x(), n.n_->force().y());
           })
      .def_property_readonly("frozen", [](const PyNode& n) { return n.n_->loop().frozen(); })
      .def_property_readonly("status", [](const PyNode& n) { return n.n_->status(); })
      .def_property_readonly("seq", [](const PyNode& n) { return n.n_->seq(); })
      .def_property_readonly("awaiting_leader", [](const PyNode& n) { return n.n_->awaiting_leader(); })
      .def_property_readonly("sub_steps", [](const PyNode& n) { return n.n_->sub_steps(); })
      .def_property_readonly("message_size", [](const PyNode& n) { return n.n_->message_size(); })
      .def_property_readonly("live", [](const PyNode& n) { return n.n_->table().live_count(); });
  m.attr("NODE_MAX_OUTSIDE") = kMaxOutside;
}
