// ringleader._core.format_csv: the rows of a table as CSV text, in C++ (report/output.py's
// trajectory.csv writer; docs/performance.md, "End to end").
//
// Floating-point columns are written as printf's "%.10g" (decimal.hpp's put_g10: the same
// characters, about three times faster than std::to_chars(general, 10)), the bytes Python's
// "%.10g" % x and np.savetxt give; integer columns as decimal integers. Non-finite values are
// spelled as Python spells them: "nan" (whatever the sign bit), "inf", "-inf". The GIL is released
// while the text is formatted.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "decimal.hpp"

namespace py = pybind11;

namespace {

using F64 = py::array_t<double, py::array::c_style | py::array::forcecast>;
using I64 = py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>;

struct Column {
  const double* f = nullptr;        // a float column, or
  const std::int64_t* i = nullptr;  // an integer column
};

constexpr std::size_t kMaxNumber = 32;  // "%.10g" of a double: at most 17 characters

char* put_double(char* p, double x) {
  if (std::isnan(x)) {
    std::memcpy(p, "nan", 3);
    return p + 3;
  }
  if (std::isinf(x)) {
    if (x < 0) *p++ = '-';
    std::memcpy(p, "inf", 3);
    return p + 3;
  }
  return ringleader_py::put_g10(p, x);
}

char* put_int(char* p, std::int64_t v) { return std::to_chars(p, p + kMaxNumber, v).ptr; }

py::bytes format_csv(const std::vector<py::array>& cols) {
  // Keep each column's converted array alive while its data pointer is used.
  std::vector<F64> floats;
  std::vector<I64> ints;
  floats.reserve(cols.size());
  ints.reserve(cols.size());
  std::vector<Column> view;
  py::ssize_t n = -1;
  for (std::size_t j = 0; j < cols.size(); ++j) {
    const py::array& c = cols[j];
    if (c.ndim() != 1) throw py::value_error("format_csv: column " + std::to_string(j) + " is not 1-D");
    if (n < 0) n = c.shape(0);
    if (c.shape(0) != n) throw py::value_error("format_csv: column " + std::to_string(j) + " has "
                                               + std::to_string(c.shape(0)) + " rows, column 0 has "
                                               + std::to_string(n));
    const char kind = c.dtype().kind();
    Column col;
    if (kind == 'f') {
      floats.emplace_back(F64::ensure(c));
      col.f = floats.back().data();
    } else if (kind == 'i' || kind == 'u' || kind == 'b') {
      ints.emplace_back(I64::ensure(c));
      col.i = ints.back().data();
    } else {
      throw py::type_error("format_csv: column " + std::to_string(j) + " is neither float nor integer");
    }
    view.push_back(col);
  }
  if (n <= 0 || view.empty()) return py::bytes("");
  const std::size_t rows = static_cast<std::size_t>(n);
  // The text is written straight into a bytes object of the most it can take (no zero fill, no
  // copy: the pages never written are never touched), then cut to what was written. A
  // std::string's resize zero-filled 14 MB for Scenario 3's 3.4 MB and copied the text once
  // more: 0.03 s in a fresh process, where every page of it is a page fault.
  PyObject* text = PyBytes_FromStringAndSize(
      nullptr, static_cast<py::ssize_t>(rows * view.size() * (kMaxNumber + 1)));
  if (!text) throw py::error_already_set();
  py::object keep = py::reinterpret_steal<py::object>(text);
  char* const base = PyBytes_AS_STRING(text);
  char* p = base;
  {
    py::gil_scoped_release release;
    for (std::size_t r = 0; r < rows; ++r) {
      for (std::size_t j = 0; j < view.size(); ++j) {
        if (j) *p++ = ',';
        p = view[j].f ? put_double(p, view[j].f[r]) : put_int(p, view[j].i[r]);
      }
      *p++ = '\n';
    }
  }
  keep.release();
  if (_PyBytes_Resize(&text, static_cast<py::ssize_t>(p - base)) != 0) throw py::error_already_set();
  return py::reinterpret_steal<py::bytes>(text);
}

// "%.1f,%.1f" of each (x, y) joined by spaces: an SVG element's points (report/svg.py), the
// characters Python's "%.1f" % v writes (std::to_chars(fixed, 1) rounds the exact binary value
// to nearest, ties to even, as Python's and printf's do; nan, inf, -inf as Python spells them).
py::str format_points(const F64& xs, const F64& ys) {
  if (xs.ndim() != 1 || ys.ndim() != 1 || xs.shape(0) != ys.shape(0))
    throw py::value_error("format_points: xs and ys must be 1-D arrays of one length");
  const py::ssize_t n = xs.shape(0);
  const double *x = xs.data(), *y = ys.data();
  std::string out;
  out.reserve(static_cast<std::size_t>(n) * 14);
  char buf[400];  // (the fixed notation of the largest double: 309 digits and ".0")
  const auto put = [&](double v) {
    if (std::isnan(v)) {
      out += "nan";
    } else if (std::isinf(v)) {
      out += v < 0 ? "-inf" : "inf";
    } else {
      const char* end = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed, 1).ptr;
      out.append(buf, static_cast<std::size_t>(end - buf));
    }
  };
  for (py::ssize_t k = 0; k < n; ++k) {
    if (k) out += ' ';
    put(x[k]);
    out += ',';
    put(y[k]);
  }
  return py::str(out);
}

}  // namespace

void bind_csv(py::module_& m) {
  m.def("format_points", &format_points, py::arg("xs"), py::arg("ys"),
        "'x,y x,y ...' with each number as Python's '%.1f' writes it (an SVG element's "
        "points).");
  m.def("format_csv", &format_csv, py::arg("columns"),
        "Rows of equal-length 1-D columns as CSV text (bytes, one line per row, no header): "
        "float columns as printf's %.10g (nan, inf, -inf as Python spells them), integer and "
        "bool columns as integers.");
}
