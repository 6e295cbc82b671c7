// ringleader._core: the peer table's Python views, shared by PeerTable and Node (peers.cpp).
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include "ringleader/peers.hpp"

namespace ringleader_py {

namespace py = pybind11;

constexpr int kPeerCapacity = 1024;  ///< peers one Python robot keeps (ids beyond: kCapacity)
using Table = ringleader::PeerTable<kPeerCapacity>;

/// Columns of fresh(): keep in step with transport/knowledge.py FRESH_COLUMNS.
constexpr int kFreshCols = 16;

const char* forgotten_name(int i);
/// float64 (n, 16), FRESH_COLUMNS, of the peers heard within silent_timeout, by id.
py::array_t<double> table_fresh(const Table& t, double now);
/// Totals: accepted, rejected {verdict: n}, forgotten {why: n}, relay counters, takeovers.
py::dict table_counters(const Table& t);
/// {id: (accepted, replayed, restarts, incarnation, seq, live, received, batch_arrived,
/// has_state, takeovers)} of every peer that ever sent a record.
py::dict table_peers(const Table& t);
/// [(t, id, why)] of the last forgettings kept (PeerTable::kForgetLog).
py::list table_forgotten(const Table& t);

}  // namespace ringleader_py
