// ringleader._core.mcap_records: MCAP Message records (https://mcap.dev/spec, op 0x05) built in
// C++ from messages that format_messages wrote, so that report/mcap_writer.py handles no
// message one by one (report/mcap.py's run.mcap writer; docs/performance.md, "End to end").
//
// A record is: opcode 0x05 (1 byte), the length of what follows (u64: 22 + the data's), the
// channel id (u16), the sequence (u32), the log time and the publish time (u64 ns each; here
// both the log time), then the data. Little-endian, packed: 31 bytes before the data.
//
// The messages come as K texts with their offsets (message j of text k is
// texts[k][offsets[k][j] : offsets[k][j + 1]]); record i takes message idx[i] of text src[i].
// The GIL is released while the records are copied.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

namespace py = pybind11;

namespace {

using I64 = py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>;
using F64 = py::array_t<double, py::array::c_style | py::array::forcecast>;
using B8 = py::array_t<bool, py::array::c_style | py::array::forcecast>;

constexpr std::size_t kFixed = 31;  // op, length, channel, sequence, log time, publish time

template <class T>
char* put_le(char* p, T v) {
  for (std::size_t k = 0; k < sizeof(T); ++k) *p++ = static_cast<char>((v >> (8 * k)) & 0xFF);
  return p;
}

py::tuple mcap_records(const py::list& texts, const py::list& offsets, const I64& src,
                       const I64& idx, const I64& channels, const I64& sequences,
                       const I64& log_times) {
  const std::size_t k_texts = texts.size();
  if (offsets.size() != k_texts)
    throw py::value_error("mcap_records: " + std::to_string(k_texts) + " texts but " +
                          std::to_string(offsets.size()) + " offset arrays");
  std::vector<const char*> base(k_texts);
  std::vector<std::size_t> text_len(k_texts);
  std::vector<I64> offs;
  offs.reserve(k_texts);
  for (std::size_t k = 0; k < k_texts; ++k) {
    py::handle t = texts[k];
    if (!PyBytes_Check(t.ptr())) throw py::type_error("mcap_records: texts must be bytes");
    base[k] = PyBytes_AS_STRING(t.ptr());
    text_len[k] = static_cast<std::size_t>(PyBytes_GET_SIZE(t.ptr()));
    offs.push_back(I64::ensure(offsets[k]));
    if (!offs.back() || offs.back().ndim() != 1 || offs.back().shape(0) < 1)
      throw py::value_error("mcap_records: offsets[" + std::to_string(k) +
                            "] is not a 1-D integer array");
    const std::int64_t* o = offs.back().data();
    const py::ssize_t n = offs.back().shape(0);
    for (py::ssize_t j = 0; j < n; ++j)
      if (o[j] < 0 || static_cast<std::size_t>(o[j]) > text_len[k] || (j > 0 && o[j] < o[j - 1]))
        throw py::value_error("mcap_records: offsets[" + std::to_string(k) +
                              "] must rise within its text's " + std::to_string(text_len[k]) +
                              " bytes");
  }
  const py::ssize_t m = src.shape(0);
  if (src.ndim() != 1 || idx.ndim() != 1 || idx.shape(0) != m || channels.shape(0) != m ||
      sequences.shape(0) != m || log_times.shape(0) != m)
    throw py::value_error("mcap_records: src, idx, channels, sequences and log_times must be "
                          "1-D arrays of one length");
  const std::int64_t *s = src.data(), *ix = idx.data(), *ch = channels.data(),
                     *sq = sequences.data(), *lt = log_times.data();
  I64 sizes(m);
  std::int64_t* size = sizes.mutable_data();
  std::size_t total = 0;
  for (py::ssize_t i = 0; i < m; ++i) {
    if (s[i] < 0 || static_cast<std::size_t>(s[i]) >= k_texts)
      throw py::value_error("mcap_records: src[" + std::to_string(i) + "] is not a text");
    const I64& o = offs[static_cast<std::size_t>(s[i])];
    if (ix[i] < 0 || ix[i] + 1 >= o.shape(0))
      throw py::value_error("mcap_records: idx[" + std::to_string(i) + "] is not a message of text " +
                            std::to_string(s[i]));
    if (ch[i] < 0 || ch[i] > 0xFFFF || sq[i] < 0 || sq[i] > 0xFFFFFFFFLL || lt[i] < 0)
      throw py::value_error("mcap_records: record " + std::to_string(i) +
                            ": a channel id (u16), sequence (u32) or log time (>= 0) out of range");
    const std::int64_t* od = o.data();
    size[i] = static_cast<std::int64_t>(kFixed) + (od[ix[i] + 1] - od[ix[i]]);
    total += static_cast<std::size_t>(size[i]);
  }
  PyObject* out = PyBytes_FromStringAndSize(nullptr, static_cast<py::ssize_t>(total));
  if (!out) throw py::error_already_set();
  py::object keep = py::reinterpret_steal<py::object>(out);
  char* p = PyBytes_AS_STRING(out);
  {
    py::gil_scoped_release release;
    for (py::ssize_t i = 0; i < m; ++i) {
      const std::int64_t* od = offs[static_cast<std::size_t>(s[i])].data();
      const std::uint64_t len = static_cast<std::uint64_t>(od[ix[i] + 1] - od[ix[i]]);
      *p++ = 0x05;
      p = put_le<std::uint64_t>(p, len + (kFixed - 9));
      p = put_le<std::uint16_t>(p, static_cast<std::uint16_t>(ch[i]));
      p = put_le<std::uint32_t>(p, static_cast<std::uint32_t>(sq[i]));
      p = put_le<std::uint64_t>(p, static_cast<std::uint64_t>(lt[i]));
      p = put_le<std::uint64_t>(p, static_cast<std::uint64_t>(lt[i]));
      std::memcpy(p, base[static_cast<std::size_t>(s[i])] + od[ix[i]], len);
      p += len;
    }
  }
  return py::make_tuple(keep, sizes);
}

// (sin(yaw / 2), cos(yaw / 2)) per row, yaw = theta[i] if theta is given, else
// atan2(vy[i], vx[i]) where moving[i], else 0: the quaternion of a heading about z. The C
// library's atan2, sin and cos, which Python's math module calls: the same bits as
// report/mcap.py's reference path (a test compares the files byte for byte).
py::tuple yaw_halves(const F64& vx, const F64& vy, const B8& moving, const py::object& theta) {
  const py::ssize_t n = vx.shape(0);
  if (vx.ndim() != 1 || vy.ndim() != 1 || moving.ndim() != 1 || vy.shape(0) != n ||
      moving.shape(0) != n)
    throw py::value_error("yaw_halves: vx, vy and moving must be 1-D arrays of one length");
  F64 th;
  if (!theta.is_none()) {
    th = F64::ensure(theta);
    if (!th || th.ndim() != 1 || th.shape(0) != n)
      throw py::value_error("yaw_halves: theta must be a 1-D array of the rows' length");
  }
  F64 sin_out(n), cos_out(n);
  const double *x = vx.data(), *y = vy.data(), *t = theta.is_none() ? nullptr : th.data();
  const bool* mv = moving.data();
  double *so = sin_out.mutable_data(), *co = cos_out.mutable_data();
  {
    py::gil_scoped_release release;
    for (py::ssize_t i = 0; i < n; ++i) {
      const double yaw = t ? t[i] : (mv[i] ? std::atan2(y[i], x[i]) : 0.0);
      const double half = yaw / 2.0;
      so[i] = std::sin(half);
      co[i] = std::cos(half);
    }
  }
  return py::make_tuple(sin_out, cos_out);
}

}  // namespace

void bind_mcap(py::module_& m) {
  m.def("mcap_records", &mcap_records, py::arg("texts"), py::arg("offsets"), py::kw_only(),
        py::arg("src"), py::arg("idx"), py::arg("channels"), py::arg("sequences"),
        py::arg("log_times"),
        "MCAP Message records (op 0x05, publish time = log time), record i the message idx[i] "
        "of texts[src[i]] (its bytes texts[k][offsets[k][j]:offsets[k][j + 1]]): (bytes of all "
        "the records in order, the size of each).");
  m.def("yaw_halves", &yaw_halves, py::arg("vx"), py::arg("vy"), py::arg("moving"),
        py::arg("theta") = py::none(),
        "(sin(yaw / 2), cos(yaw / 2)) per row: yaw = theta if given, else atan2(vy, vx) where "
        "moving, else 0 (the C library's functions, as Python's math module).");
}
