// ringleader._core.PeerTable: NumPy/bytes <-> ringleader/peers.hpp translation only.
//
// The per-record path of a robot (decode, the replay / spoof / dead rules, the table) runs here in
// C++, a whole relay batch per call: at 64 robots a tick holds 63 records, and doing them one by
// one in Python was the largest share of a robot's tick (docs/performance.md, "Scale").
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <string>
#include <vector>

#include "peers_py.hpp"
#include "ringleader/agreement.hpp"
#include "ringleader/peers.hpp"

namespace py = pybind11;
using namespace ringleader;

namespace ringleader_py {

const char* forgotten_name(int i) {
  static const char* names[] = {"liveliness", "leaving", "expired"};
  return (i >= 0 && i < 3) ? names[i] : "?";
}

py::array_t<double> table_fresh(const Table& t, double now) {
  const int n = t.for_each_fresh(now, [](const Table::Peer&) {});
  py::array_t<double> a({static_cast<py::ssize_t>(n), static_cast<py::ssize_t>(kFreshCols)});
  double* d = a.mutable_data();
  t.for_each_fresh(now, [&d](const Table::Peer& p) {
    const wire::StateMsg& s = p.state;
    const double row[kFreshCols] = {double(s.id), double(s.incarnation), double(s.seq),
                                    double(s.status), s.t, s.x, s.y, s.vx, s.vy, s.q, s.r_min,
                                    s.lx, s.ly, s.lvx, s.lvy, p.received};
    for (int j = 0; j < kFreshCols; ++j) *d++ = row[j];
  });
  return a;
}

py::dict table_counters(const Table& t) {
  py::dict rejected, forgotten, d;
  for (int v = 1; v < static_cast<int>(wire::Verdict::kCount); ++v) {
    const auto n = t.verdicts(static_cast<wire::Verdict>(v));
    if (n) rejected[wire::reject_name(static_cast<wire::Verdict>(v))] = n;
  }
  for (int f = 0; f < static_cast<int>(Forgotten::kCount); ++f) {
    const auto n = t.forgotten(static_cast<Forgotten>(f));
    if (n) forgotten[forgotten_name(f)] = n;
  }
  d["accepted"] = t.accepted();
  d["rejected"] = rejected;
  d["forgotten"] = forgotten;
  d["batches"] = t.batches();
  d["bad_batches"] = t.bad_batches();
  d["relay_duplicates"] = t.relay_duplicates();
  d["batch_arrived_unknown"] = t.batch_arrived_other();
  d["takeovers"] = t.takeovers();
  return d;
}

py::dict table_peers(const Table& t) {
  py::dict d;
  t.for_each_known_ever([&d](const Table::Peer& p) {
    d[py::int_(p.id)] = py::make_tuple(p.accepted, p.replayed, p.restarts,
                                       p.has_state ? py::object(py::int_(p.state.incarnation)) : py::none(),
                                       p.has_state ? py::object(py::int_(p.state.seq)) : py::none(),
                                       p.live, p.received, p.batch_arrived, p.has_state,
                                       p.takeovers);
  });
  return d;
}

py::list table_forgotten(const Table& t) {
  py::list l;
  const std::uint64_t n = t.forget_events();
  const int kept = n < static_cast<std::uint64_t>(Table::kForgetLog) ? static_cast<int>(n)
                                                                      : Table::kForgetLog;
  for (int i = 0; i < kept; ++i) {
    const ForgetEvent& e = t.forget_event(i);
    l.append(py::make_tuple(e.t, e.id, forgotten_name(static_cast<int>(e.why))));
  }
  return l;
}

}  // namespace ringleader_py

namespace {

using namespace ringleader_py;

Forgotten forgotten_of(const std::string& why) {
  if (why == "liveliness") return Forgotten::kLiveliness;
  if (why == "leaving") return Forgotten::kLeaving;
  if (why == "expired") return Forgotten::kExpired;
  throw py::value_error("forget: reason must be liveliness, leaving or expired, got '" + why + "'");
}

py::tuple state_tuple(const wire::StateMsg& s) {
  // The order of codec.State: magic version status id flags incarnation seq t x y vx vy q r_min
  // lx ly lvx lvy wall (v1's fields, for v2 too).
  return py::make_tuple(py::bytes("RL"), static_cast<int>(s.version), s.status, s.id, 0,
                        s.incarnation, s.seq, s.t, s.x, s.y, s.vx, s.vy, s.q, s.r_min, s.lx,
                        s.ly, s.lvx, s.lvy, s.wall);
}

class PyPeerTable {
 public:
  PyPeerTable(int self_id, double silent_timeout) {
    if (!(silent_timeout > 0.0))
      throw py::value_error("silent_timeout must be > 0, got " + std::to_string(silent_timeout));
    t_.reset(self_id, silent_timeout);
  }

  int offer(py::buffer payload, int key_id, double now) {
    py::buffer_info b = payload.request();
    return static_cast<int>(
        t_.offer(static_cast<const unsigned char*>(b.ptr), static_cast<std::size_t>(b.size * b.itemsize),
                 key_id, now));
  }

  py::tuple ingest(const py::list& batches, double now) {
    t_.begin_ingest();
    int n = 0, bad = 0;
    for (py::handle h : batches) {
      if (!PyBytes_Check(h.ptr())) {
        ++bad;
        continue;
      }
      char* p = nullptr;
      Py_ssize_t len = 0;
      PyBytes_AsStringAndSize(h.ptr(), &p, &len);
      ++n;
      if (t_.ingest_batch(reinterpret_cast<const unsigned char*>(p), static_cast<std::size_t>(len),
                          now) < 0)
        ++bad;
    }
    return py::make_tuple(n, bad);
  }

  py::list expire(double now) {
    std::vector<int> out(static_cast<std::size_t>(kPeerCapacity));
    const int n = t_.expire(now, out.data(), kPeerCapacity);
    py::list l;
    for (int i = 0; i < n; ++i) l.append(out[static_cast<std::size_t>(i)]);
    return l;
  }

  py::array_t<double> fresh(double now) const { return table_fresh(t_, now); }

  py::array_t<double> neighbours(double now) const {
    const int n = t_.for_each_fresh(now, [](const Table::Peer&) {});
    py::array_t<double> a({static_cast<py::ssize_t>(n), static_cast<py::ssize_t>(5)});
    double* d = a.mutable_data();
    t_.for_each_fresh(now, [&d](const Table::Peer& p) {
      const wire::StateMsg& s = p.state;
      *d++ = s.x;
      *d++ = s.y;
      *d++ = s.q;
      *d++ = s.r_min;
      *d++ = s.status == wire::kActive ? 1.0 : 0.0;
    });
    return a;
  }

  py::object state(int id) const {
    const Table::Peer* p = t_.peer(id);
    if (p == nullptr || !p->live) return py::none();
    return state_tuple(p->state);
  }
  py::object last_incarnation(int id) const {
    const Table::Peer* p = t_.peer(id);
    if (p == nullptr || !p->has_state) return py::none();
    return py::int_(p->state.incarnation);
  }
  py::object received_at(int id) const {
    const Table::Peer* p = t_.peer(id);
    if (p == nullptr || !p->live) return py::none();
    return py::float_(p->received);
  }
  py::list live_ids() const {
    py::list l;
    t_.for_each_known_ever([&l](const Table::Peer& p) {
      if (p.live) l.append(p.id);
    });
    return l;
  }

  py::dict counters() const { return table_counters(t_); }
  py::dict peers() const { return table_peers(t_); }

  Table t_;
};

constexpr int kHistoryCapacity = 1024;
using History = LeaderHistory<kHistoryCapacity>;

}  // namespace

void bind_peers(py::module_& m) {
  py::class_<PyPeerTable>(m, "PeerTable",
                          "What one robot knows of the others (ringleader/peers.hpp; the Python "
                          "face is ringleader.transport.knowledge.PeerTable).")
      .def(py::init<int, double>(), py::arg("self_id"), py::arg("silent_timeout"))
      .def("offer", &PyPeerTable::offer, py::arg("payload"), py::arg("key_id"), py::arg("now"),
           "Decode one state message that arrived on robot key_id's key (-1: no key check) and "
           "take it in; returns the verdict code (0 accepted, see VERDICTS).")
      .def("ingest", &PyPeerTable::ingest, py::arg("batches"), py::arg("now"),
           "Take in every record of these relay batches (a list of bytes): one ingest call. "
           "Returns (batches, malformed batches).")
      .def("count", [](PyPeerTable& t, int v) {
             if (v < 1 || v >= static_cast<int>(wire::Verdict::kCount))
               throw py::value_error("count: not a reject code");
             t.t_.count(static_cast<wire::Verdict>(v));
           }, py::arg("verdict"))
      .def("mark_dead", [](PyPeerTable& t, int id, double now) { return t.t_.mark_dead(id, now); },
           py::arg("id"), py::arg("now"))
      .def("mark_alive", [](PyPeerTable& t, int id) { t.t_.mark_alive(id); }, py::arg("id"))
      .def("forget", [](PyPeerTable& t, int id, const std::string& why) {
             return t.t_.forget(id, forgotten_of(why));
           }, py::arg("id"), py::arg("reason") = "liveliness")
      .def("expire", &PyPeerTable::expire, py::arg("now"))
      .def("fresh", &PyPeerTable::fresh, py::arg("now"),
           "float64 (n, 16): id, incarnation, seq, status, t, x, y, vx, vy, q, r_min, lx, ly, "
           "lvx, lvy, received of the peers heard within silent_timeout, by id")
      .def("neighbours", &PyPeerTable::neighbours, py::arg("now"),
           "float64 (n, 5): x, y, q, r_min, active of the same peers (Onboard.set_neighbours)")
      .def("lagging", [](const PyPeerTable& t, double now, double max_age, double window) {
             return t.t_.lagging(now, max_age, window);
           }, py::arg("now"), py::arg("max_age"), py::arg("window"),
           "how many fresh peers' last states are older than max_age but no older than window "
           "(now - sender's stamp): the peers a robot catching up waits for")
      .def("forgotten", [](const PyPeerTable& t) { return table_forgotten(t.t_); },
           "[(t, id, why)]: the last forgettings (at most 64)")
      .def("state", &PyPeerTable::state, py::arg("id"))
      .def("last_incarnation", &PyPeerTable::last_incarnation, py::arg("id"))
      .def("received_at", &PyPeerTable::received_at, py::arg("id"))
      .def("live_ids", &PyPeerTable::live_ids)
      .def("counters", &PyPeerTable::counters)
      .def("peers", &PyPeerTable::peers)
      .def_property_readonly("last_verdict", [](const PyPeerTable& t) {
             return static_cast<int>(t.t_.last_verdict());
           })
      .def("__len__", [](const PyPeerTable& t) { return t.t_.live_count(); });
  py::class_<History>(m, "LeaderHistory",
                      "A robot's own leader copies at its last `depth` ticks (agreement.hpp).")
      .def(py::init([](int depth) {
             if (depth < 2 || depth > kHistoryCapacity)
               throw py::value_error("LeaderHistory: depth must be 2.." +
                                     std::to_string(kHistoryCapacity));
             History h;
             h.reset(depth);
             return h;
           }), py::arg("depth"))
      .def("reset", [](History& h) { h.reset(h.depth()); })
      .def("record", [](History& h, std::int64_t tick, double x, double y, double vx, double vy) {
             const double c[4] = {x, y, vx, vy};
             h.record(tick, c);
           }, py::arg("tick"), py::arg("x"), py::arg("y"), py::arg("vx"), py::arg("vy"))
      .def("at", [](const History& h, std::int64_t tick) -> py::object {
             const double* v = h.at(tick);
             if (v == nullptr) return py::none();
             return py::make_tuple(v[0], v[1], v[2], v[3]);
           }, py::arg("tick"));
  m.def("leader_disagreement",
        [](const PyPeerTable& t, double now, double period, const History& h, double x, double y,
           double vx, double vy) {
          if (!(period > 0.0)) throw py::value_error("leader_disagreement: period must be > 0");
          const double lead[4] = {x, y, vx, vy};
          double d[4];
          const int n = leader_disagreement(t.t_, now, period, h, lead, d);
          return py::make_tuple(n, d[0], d[1], d[2], d[3]);
        },
        py::arg("table"), py::arg("now"), py::arg("period"), py::arg("history"), py::arg("x"),
        py::arg("y"), py::arg("vx"), py::arg("vy"),
        "(n, dx, dy, dvx, dvy): the sum over the n active fresh peers of their leader copy minus "
        "ours at their stamp's tick (agreement.hpp)");
  py::list names;
  for (int v = 0; v < static_cast<int>(wire::Verdict::kCount); ++v)
    names.append(wire::reject_name(static_cast<wire::Verdict>(v)));
  m.attr("VERDICTS") = names;
  m.attr("PEER_CAPACITY") = kPeerCapacity;
}
