// run.mcap's Message records and chunks, built in C++ (https://mcap.dev/spec), so that
// report/mcap_writer.py handles no message one by one (report/mcap.py's run.mcap writer;
// docs/performance.md, "End to end").
//
// A Message record (op 0x05) is: the opcode (1 byte), the length of what follows (u64: 22 + the
// data's), the channel id (u16), the sequence (u32), the log time and the publish time (u64 ns
// each; here both the log time), then the data. Little-endian, packed: 31 bytes before the data.
//
// McapChunker takes a part's messages as a few streams, one per channel (a text of messages
// and their offsets, as format_messages writes them, with an order key and a log time each),
// merges them by key into records, and cuts the records into chunks by the mcap package
// writer's rule (a chunk closes after the record that takes it past chunk_size bytes; the first
// chunk opens with the Schema and Channel records). A closed chunk (McapChunk) is its
// uncompressed records, exported through the buffer protocol (compressed and checksummed in
// Python with no copy), and its MessageIndex records. The GIL is released while records are
// copied.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <new>
#include <cstdint>
#include <cstring>
#include <limits>
#include <memory>
#include <string>
#include <utility>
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

// A growable byte buffer (malloc'd, grown by realloc, never zero-filled: every byte is written).
class Buf {
 public:
  Buf() = default;
  Buf(const Buf&) = delete;
  Buf& operator=(const Buf&) = delete;
  ~Buf() { std::free(p_); }
  // room for `more` bytes at the end; returns where they go (size() grows by `more`)
  char* extend(std::size_t more) {
    if (n_ + more > cap_) {
      const std::size_t cap = std::max(n_ + more, cap_ + cap_ / 2 + 4096);
      char* q = static_cast<char*>(std::realloc(p_, cap));
      if (!q) throw std::bad_alloc();
      p_ = q;
      cap_ = cap;
    }
    char* at = p_ + n_;
    n_ += more;
    return at;
  }
  void reserve(std::size_t cap) {
    if (cap > cap_) {
      const std::size_t n = n_;
      extend(cap - n_);
      n_ = n;
    }
  }
  void swap(Buf& o) noexcept {
    std::swap(p_, o.p_);
    std::swap(n_, o.n_);
    std::swap(cap_, o.cap_);
  }
  void clear() { n_ = 0; }
  char* data() { return p_; }
  std::size_t size() const { return n_; }
  std::size_t capacity() const { return cap_; }

 private:
  char* p_ = nullptr;
  std::size_t n_ = 0, cap_ = 0;
};

// A closed chunk: its records (the body of the Chunk record, uncompressed), the times of its
// messages and one MessageIndex record (op 0x07) per channel in it, in the order the channels
// first appear in it.
struct Chunk {
  Buf body;
  std::uint64_t t0 = 0, t1 = 0;
  std::string indexes;                                      // the MessageIndex records
  std::vector<std::pair<std::uint16_t, std::uint64_t>> at;  // (channel, its record's offset)
};

class McapChunker {
 public:
  McapChunker(const py::bytes& prefix, int n_channels, std::int64_t chunk_size)
      : n_channels_(n_channels), chunk_size_(static_cast<std::size_t>(chunk_size)) {
    if (n_channels < 1 || n_channels > 0xFFFF)
      throw py::value_error("McapChunker: n_channels must be 1 .. 65535");
    if (chunk_size < 1) throw py::value_error("McapChunker: chunk_size must be >= 1 byte");
    const std::string p = prefix;
    if (!p.empty()) std::memcpy(cur_.extend(p.size()), p.data(), p.size());
    prefix_len_ = cur_.size();
    seq_.assign(static_cast<std::size_t>(n_channels) + 1, 0);
    count_.assign(static_cast<std::size_t>(n_channels) + 1, 0);
    entries_.resize(static_cast<std::size_t>(n_channels) + 1);
  }

  // streams: (channel id, order keys, log times, text, offsets): message j of a stream is
  // text[offsets[j]:offsets[j + 1]], its key keys[j] (non-decreasing within the stream) and its
  // log time log_times[j] (ns, >= 0). The records are written in key order, a tie to the stream
  // given first (and within a stream in its order); each channel's sequence numbers count on
  // from the messages added before. Returns the chunks closed meanwhile.
  std::vector<std::unique_ptr<Chunk>> add(const py::list& streams) {
    struct Stream {
      std::uint16_t ch;
      I64 keys, log, offsets;
      const char* text;
      py::ssize_t n;
    };
    std::vector<Stream> in;
    in.reserve(streams.size());
    std::vector<py::object> keep;  // the texts, alive while the GIL is released
    for (std::size_t k = 0; k < streams.size(); ++k) {
      const std::string name = "McapChunker.add: stream " + std::to_string(k);
      auto t = py::reinterpret_borrow<py::object>(streams[k]);
      if (!py::isinstance<py::tuple>(t) || py::len(t) != 5)
        throw py::type_error(name + " is not (channel id, keys, log times, text, offsets)");
      auto tup = t.cast<py::tuple>();
      const long ch = tup[0].cast<long>();
      if (ch < 1 || ch > n_channels_)
        throw py::value_error(name + ": channel id " + std::to_string(ch) + " is not one of 1.." +
                              std::to_string(n_channels_));
      py::object text = tup[3];
      if (!PyBytes_Check(text.ptr())) throw py::type_error(name + ": the text must be bytes");
      Stream s{static_cast<std::uint16_t>(ch), I64::ensure(tup[1]), I64::ensure(tup[2]),
               I64::ensure(tup[4]), PyBytes_AS_STRING(text.ptr()), 0};
      if (!s.keys || !s.log || !s.offsets || s.keys.ndim() != 1 || s.log.ndim() != 1 ||
          s.offsets.ndim() != 1)
        throw py::value_error(name + ": keys, log times and offsets must be 1-D integer arrays");
      s.n = s.keys.shape(0);
      if (s.log.shape(0) != s.n || s.offsets.shape(0) != s.n + 1)
        throw py::value_error(name + ": " + std::to_string(s.n) + " keys, " +
                              std::to_string(s.log.shape(0)) + " log times and " +
                              std::to_string(s.offsets.shape(0)) +
                              " offsets (one more than the messages)");
      const auto len = static_cast<std::int64_t>(PyBytes_GET_SIZE(text.ptr()));
      const std::int64_t *o = s.offsets.data(), *key = s.keys.data(), *lt = s.log.data();
      for (py::ssize_t j = 0; j <= s.n; ++j)
        if (o[j] < 0 || o[j] > len || (j > 0 && o[j] < o[j - 1]))
          throw py::value_error(name + ": the offsets must rise within its text's " +
                                std::to_string(len) + " bytes");
      for (py::ssize_t j = 0; j < s.n; ++j)
        if (lt[j] < 0 || (j > 0 && key[j] < key[j - 1]))
          throw py::value_error(name + ": a log time < 0 or a key below the one before");
      if (seq_[s.ch] + static_cast<std::uint64_t>(s.n) > 0xFFFFFFFFull)
        throw py::value_error(name + ": more than 2^32 messages on one channel");
      keep.push_back(text);
      in.push_back(std::move(s));
    }
    std::vector<std::unique_ptr<Chunk>> closed;
    {
      py::gil_scoped_release release;
      std::vector<py::ssize_t> next(in.size(), 0);
      while (true) {
        int best = -1;
        std::int64_t best_key = 0;
        for (std::size_t k = 0; k < in.size(); ++k) {
          if (next[k] >= in[k].n) continue;
          const std::int64_t key = in[k].keys.data()[next[k]];
          if (best < 0 || key < best_key) {
            best = static_cast<int>(k);
            best_key = key;
          }
        }
        if (best < 0) break;
        Stream& s = in[static_cast<std::size_t>(best)];
        const py::ssize_t j = next[static_cast<std::size_t>(best)]++;
        const std::int64_t* o = s.offsets.data();
        put_record(s.ch, static_cast<std::uint64_t>(s.log.data()[j]), s.text + o[j],
                   static_cast<std::size_t>(o[j + 1] - o[j]));
        if (cur_.size() > chunk_size_) closed.push_back(close_chunk());
      }
    }
    return closed;
  }

  // The records not yet in a chunk as the last chunk (None when there are none).
  std::unique_ptr<Chunk> close() { return cur_.size() > prefix_len_ ? close_chunk() : nullptr; }

  std::uint64_t messages() const { return n_; }
  std::uint64_t t_start() const { return n_ ? t_start_ : 0; }
  std::uint64_t t_end() const { return t_end_; }
  // (channel id, messages) for each channel with a message, in the order of their first message.
  std::vector<std::pair<int, std::uint64_t>> channel_counts() const {
    std::vector<std::pair<int, std::uint64_t>> out;
    for (std::uint16_t c : first_) out.emplace_back(c, count_[c]);
    return out;
  }

 private:
  void put_record(std::uint16_t ch, std::uint64_t t, const char* data, std::size_t len) {
    const std::size_t at = cur_.size();
    char* p = cur_.extend(kFixed + len);
    *p++ = 0x05;
    p = put_le<std::uint64_t>(p, len + (kFixed - 9));
    p = put_le<std::uint16_t>(p, ch);
    p = put_le<std::uint32_t>(p, static_cast<std::uint32_t>(seq_[ch]++));
    p = put_le<std::uint64_t>(p, t);
    p = put_le<std::uint64_t>(p, t);
    std::memcpy(p, data, len);
    if (entries_[ch].empty()) chunk_first_.push_back(ch);
    entries_[ch].emplace_back(t, at);
    if (count_[ch]++ == 0) first_.push_back(ch);
    if (n_ == 0 || t < t_start_) t_start_ = t;
    if (t > t_end_) t_end_ = t;
    if (chunk_n_ == 0 || t < chunk_t0_) chunk_t0_ = t;
    if (chunk_n_ == 0 || t > chunk_t1_) chunk_t1_ = t;
    ++n_;
    ++chunk_n_;
  }

  std::unique_ptr<Chunk> close_chunk() {
    auto c = std::make_unique<Chunk>();
    c->body.swap(cur_);
    cur_.clear();
    cur_.reserve(c->body.capacity());
    c->t0 = chunk_t0_;
    c->t1 = chunk_t1_;
    for (std::uint16_t ch : chunk_first_) {
      auto& e = entries_[ch];
      c->at.emplace_back(ch, c->indexes.size());
      const std::size_t bytes = 16 * e.size(), at = c->indexes.size();
      c->indexes.resize(at + 15 + bytes);
      char* p = c->indexes.data() + at;
      *p++ = 0x07;
      p = put_le<std::uint64_t>(p, 6 + bytes);
      p = put_le<std::uint16_t>(p, ch);
      p = put_le<std::uint32_t>(p, static_cast<std::uint32_t>(bytes));
      for (const auto& te : e) {
        p = put_le<std::uint64_t>(p, te.first);
        p = put_le<std::uint64_t>(p, te.second);
      }
      e.clear();
    }
    chunk_first_.clear();
    chunk_n_ = 0;
    prefix_len_ = 0;
    return c;
  }

  int n_channels_;
  std::size_t chunk_size_, prefix_len_ = 0;
  Buf cur_;  // the open chunk's records (the first opens with the prefix)
  std::vector<std::uint64_t> seq_, count_;
  std::vector<std::vector<std::pair<std::uint64_t, std::uint64_t>>> entries_;  // (t, offset)
  std::vector<std::uint16_t> chunk_first_, first_;  // channels in first-message order
  std::uint64_t n_ = 0, t_start_ = 0, t_end_ = 0, chunk_n_ = 0, chunk_t0_ = 0, chunk_t1_ = 0;
};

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
  py::class_<Chunk>(m, "McapChunk", py::buffer_protocol(),
                    "A closed MCAP chunk: its records, uncompressed (the buffer: bytes(chunk)), "
                    "the times of its first and last message, its MessageIndex records.")
      .def_buffer([](Chunk& c) {
        return py::buffer_info(c.body.data(), 1, py::format_descriptor<std::uint8_t>::format(), 1,
                               {static_cast<py::ssize_t>(c.body.size())}, {1}, true);
      })
      .def("__len__", [](const Chunk& c) { return c.body.size(); })
      .def_readonly("t0", &Chunk::t0, "the earliest log time of its messages, ns")
      .def_readonly("t1", &Chunk::t1, "the latest log time of its messages, ns")
      .def_property_readonly("indexes", [](const Chunk& c) { return py::bytes(c.indexes); },
                             "its MessageIndex records, one per channel in it (first-message order)")
      .def_readonly("index_at", &Chunk::at,
                    "(channel id, offset of its MessageIndex record in indexes) per channel");
  py::class_<McapChunker>(m, "McapChunker",
                          "MCAP Message records merged from per-channel streams and cut into "
                          "chunks (bindings/mcap.cpp).")
      .def(py::init<const py::bytes&, int, std::int64_t>(), py::arg("prefix"),
           py::arg("n_channels"), py::arg("chunk_size"))
      .def("add", &McapChunker::add, py::arg("streams"),
           "streams: (channel id, keys, log times, text, offsets) each; returns the chunks closed.")
      .def("close", &McapChunker::close, "the last chunk, or None")
      .def_property_readonly("messages", &McapChunker::messages)
      .def_property_readonly("t_start", &McapChunker::t_start)
      .def_property_readonly("t_end", &McapChunker::t_end)
      .def_property_readonly("channel_counts", &McapChunker::channel_counts);
  m.def("yaw_halves", &yaw_halves, py::arg("vx"), py::arg("vy"), py::arg("moving"),
        py::arg("theta") = py::none(),
        "(sin(yaw / 2), cos(yaw / 2)) per row: yaw = theta if given, else atan2(vy, vx) where "
        "moving, else 0 (the C library's functions, as Python's math module).");
}
