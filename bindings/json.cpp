// ringleader._core.format_messages: many JSON messages from one template and columns of numbers,
// in C++ (report/mcap.py's run.mcap writer; docs/performance.md, "End to end").
//
// A message is  head(g) + row(r0) + sep + row(r0 + 1) + ... + row(r1 - 1) + tail(g)  for group g
// and its rows r0 = row_starts[g] .. r1 = row_starts[g + 1] (no rows: head + tail). A template is
// literal text with fields: "{$k}" is group column k (of group g), "{@k}" row column k (of row r;
// only in the row template). JSON never contains "{$" or "{@", so the templates are the JSON texts
// themselves. A column is
//   - a float array: each value to ten significant digits (trajectory.csv's "%.10g"), written as
//     Python's repr writes the double nearest to them (fixed notation for decimal exponents
//     -4 .. 15, with ".0" when it is integral, else d.ddde+XX: decimal.hpp's put_repr10), i.e.
//     what json.dumps(float("%.10g" % x)) writes; a NaN or an infinity as JSON's null;
//   - an integer or bool array: decimal integers;
//   - a pair (integer array, list of str): each value picks a string of the list, written as it is
//     (raw text: the caller gives JSON fragments).
// The GIL is released while the text is formatted.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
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

constexpr std::size_t kMaxNumber = 32;  // a number: at most 20 characters (an int64)

// A finite x as ten significant digits in repr's layout (decimal.hpp); NaN and infinities as
// JSON's null.
char* put_number(char* p, double x) {
  if (!std::isfinite(x)) {
    std::memcpy(p, "null", 4);
    return p + 4;
  }
  return ringleader_py::put_repr10(p, x);
}

struct Column {
  const double* f = nullptr;        // a float column, or
  const std::int64_t* i = nullptr;  // an integer column (or the indices of a string column)
  int table = -1;                   // >= 0: the string column's table
  py::ssize_t size = 0;
};

struct Field {
  std::size_t lit_begin = 0, lit_end = 0;  // the literal text before the field
  bool row = false;                        // row column (else group column)
  int column = -1;                         // -1: no field (the template's last literal)
};

struct Template {
  std::string text;
  std::vector<Field> parts;
};

// "{$k}" / "{@k}" fields of `text`; `what` names the template in errors.
Template compile(const std::string& text, const char* what, bool rows_allowed, std::size_t n_group,
                 std::size_t n_row) {
  Template t;
  t.text = text;
  std::size_t lit = 0, k = 0;
  while (k + 1 < text.size()) {
    if (text[k] == '{' && (text[k + 1] == '$' || text[k + 1] == '@')) {
      const bool row = text[k + 1] == '@';
      std::size_t j = k + 2;
      int col = 0;
      bool any = false;
      while (j < text.size() && text[j] >= '0' && text[j] <= '9' && col < 100000) {
        col = col * 10 + (text[j] - '0');
        any = true;
        ++j;
      }
      if (!any || j >= text.size() || text[j] != '}')
        throw py::value_error(std::string("format_messages: ") + what + " template: a field at " +
                              std::to_string(k) + " is not {$k} or {@k}");
      if (row && !rows_allowed)
        throw py::value_error(std::string("format_messages: ") + what +
                              " template names a row column ({@" + std::to_string(col) +
                              "}): only the row template may");
      const std::size_t n = row ? n_row : n_group;
      if (static_cast<std::size_t>(col) >= n)
        throw py::value_error(std::string("format_messages: ") + what + " template names " +
                              (row ? "row" : "group") + " column " + std::to_string(col) +
                              " but " + std::to_string(n) + " were given");
      t.parts.push_back(Field{lit, k, row, col});
      k = j + 1;
      lit = k;
    } else {
      ++k;
    }
  }
  t.parts.push_back(Field{lit, text.size(), false, -1});
  return t;
}

struct Columns {
  std::vector<F64> floats;
  std::vector<I64> ints;
  std::vector<Column> view;
};

void take_columns(const py::list& cols, const char* what, Columns& out,
                  std::vector<std::vector<std::string>>& tables, std::vector<std::size_t>& longest) {
  out.floats.reserve(cols.size());
  out.ints.reserve(cols.size());
  for (std::size_t j = 0; j < cols.size(); ++j) {
    py::handle c = cols[j];
    const std::string name = std::string(what) + " column " + std::to_string(j);
    Column col;
    if (py::isinstance<py::tuple>(c)) {
      auto tup = c.cast<py::tuple>();
      if (tup.size() != 2)
        throw py::value_error("format_messages: " + name + ": a string column is (indices, strings)");
      out.ints.emplace_back(I64::ensure(tup[0]));
      if (!out.ints.back()) throw py::error_already_set();
      tables.push_back(tup[1].cast<std::vector<std::string>>());
      std::size_t m = 0;
      for (const auto& s : tables.back()) m = std::max(m, s.size());
      longest.push_back(m);
      col.table = static_cast<int>(tables.size()) - 1;
      const auto& idx = out.ints.back();
      col.i = idx.data();
      col.size = idx.ndim() == 1 ? idx.shape(0) : -1;
      const auto n = static_cast<std::int64_t>(tables.back().size());
      for (py::ssize_t r = 0; r < col.size; ++r)
        if (col.i[r] < 0 || col.i[r] >= n)
          throw py::value_error("format_messages: " + name + ": index " + std::to_string(col.i[r]) +
                                " is not one of its " + std::to_string(n) + " strings");
    } else {
      auto a = py::array::ensure(c);
      if (!a) throw py::type_error("format_messages: " + name + " is not an array");
      const char kind = a.dtype().kind();
      if (kind == 'f') {
        out.floats.emplace_back(F64::ensure(a));
        col.f = out.floats.back().data();
      } else if (kind == 'i' || kind == 'u' || kind == 'b') {
        out.ints.emplace_back(I64::ensure(a));
        col.i = out.ints.back().data();
      } else {
        throw py::type_error("format_messages: " + name + " is neither float, integer nor (indices, strings)");
      }
      col.size = a.ndim() == 1 ? a.shape(0) : -1;
    }
    if (col.size < 0) throw py::value_error("format_messages: " + name + " is not 1-D");
    out.view.push_back(col);
  }
}

// The most characters a template's fields can take.
std::size_t bound(const Template& t, const std::vector<Column>& g, const std::vector<Column>& r,
                  const std::vector<std::size_t>& longest) {
  std::size_t n = t.text.size();
  for (const Field& f : t.parts) {
    if (f.column < 0) continue;
    const Column& c = (f.row ? r : g)[static_cast<std::size_t>(f.column)];
    n += c.table >= 0 ? longest[static_cast<std::size_t>(c.table)] : kMaxNumber;
  }
  return n;
}

char* put(char* p, const Template& t, const std::vector<Column>& g, const std::vector<Column>& r,
          const std::vector<std::vector<std::string>>& tables, py::ssize_t gi, py::ssize_t ri) {
  for (const Field& f : t.parts) {
    const std::size_t n = f.lit_end - f.lit_begin;
    std::memcpy(p, t.text.data() + f.lit_begin, n);
    p += n;
    if (f.column < 0) break;
    const Column& c = (f.row ? r : g)[static_cast<std::size_t>(f.column)];
    const py::ssize_t at = f.row ? ri : gi;
    if (c.f) {
      p = put_number(p, c.f[at]);
    } else if (c.table >= 0) {
      const std::string& s = tables[static_cast<std::size_t>(c.table)][static_cast<std::size_t>(c.i[at])];
      std::memcpy(p, s.data(), s.size());
      p += s.size();
    } else {
      p = std::to_chars(p, p + kMaxNumber, c.i[at]).ptr;
    }
  }
  return p;
}

py::tuple format_messages(const std::string& head, const std::string& row, const std::string& tail,
                          const py::list& group_columns, const py::list& row_columns,
                          const py::object& row_starts, const std::string& separator) {
  std::vector<std::vector<std::string>> tables;
  std::vector<std::size_t> longest;
  Columns g, r;
  take_columns(group_columns, "group", g, tables, longest);
  take_columns(row_columns, "row", r, tables, longest);
  const bool has_rows = !row_starts.is_none();
  I64 starts;
  py::ssize_t n_groups = -1;
  if (has_rows) {
    starts = I64::ensure(row_starts);
    if (!starts || starts.ndim() != 1 || starts.shape(0) < 1)
      throw py::value_error("format_messages: row_starts is not a 1-D integer array of groups + 1");
    n_groups = starts.shape(0) - 1;
  }
  for (std::size_t j = 0; j < g.view.size(); ++j) {
    if (n_groups < 0) n_groups = g.view[j].size;
    if (g.view[j].size != n_groups)
      throw py::value_error("format_messages: group column " + std::to_string(j) + " has " +
                            std::to_string(g.view[j].size) + " values for " +
                            std::to_string(n_groups) + " groups");
  }
  if (n_groups < 0)
    throw py::value_error("format_messages: no group column and no row_starts: how many messages?");
  py::ssize_t n_rows = -1;
  for (std::size_t j = 0; j < r.view.size(); ++j) {
    if (n_rows < 0) n_rows = r.view[j].size;
    if (r.view[j].size != n_rows)
      throw py::value_error("format_messages: row column " + std::to_string(j) + " has " +
                            std::to_string(r.view[j].size) + " values, row column 0 has " +
                            std::to_string(n_rows));
  }
  if (n_rows < 0) n_rows = 0;
  if (has_rows) {
    const std::int64_t* s = starts.data();
    for (py::ssize_t k = 0; k <= n_groups; ++k)
      if (s[k] < 0 || s[k] > n_rows || (k > 0 && s[k] < s[k - 1]))
        throw py::value_error("format_messages: row_starts must rise from 0 to the " +
                              std::to_string(n_rows) + " rows of the row columns (at " +
                              std::to_string(k) + ": " + std::to_string(s[k]) + ")");
  }
  if (!has_rows && !row.empty())
    throw py::value_error("format_messages: a row template without row_starts");
  const Template th = compile(head, "head", false, g.view.size(), r.view.size());
  const Template tr = compile(row, "row", true, g.view.size(), r.view.size());
  const Template tt = compile(tail, "tail", false, g.view.size(), r.view.size());

  I64 offsets(n_groups + 1);
  std::int64_t* off = offsets.mutable_data();
  const std::size_t per_group = bound(th, g.view, r.view, longest) + bound(tt, g.view, r.view, longest);
  const std::size_t per_row = bound(tr, g.view, r.view, longest) + separator.size();
  const std::int64_t* s = has_rows ? starts.data() : nullptr;
  const std::size_t rows_used = has_rows ? static_cast<std::size_t>(s[n_groups] - s[0]) : 0;
  const std::size_t most = static_cast<std::size_t>(n_groups) * per_group + rows_used * per_row;
  // The text is written straight into a bytes object of the most it can take (no zero fill, no
  // copy), then cut to what was written.
  PyObject* text = PyBytes_FromStringAndSize(nullptr, static_cast<py::ssize_t>(most));
  if (!text) throw py::error_already_set();
  py::object keep = py::reinterpret_steal<py::object>(text);
  char* const base = PyBytes_AS_STRING(text);
  char* p = base;
  {
    py::gil_scoped_release release;
    for (py::ssize_t gi = 0; gi < n_groups; ++gi) {
      off[gi] = p - base;
      p = put(p, th, g.view, r.view, tables, gi, -1);
      if (has_rows) {
        for (std::int64_t ri = s[gi]; ri < s[gi + 1]; ++ri) {
          if (ri > s[gi]) {
            std::memcpy(p, separator.data(), separator.size());
            p += separator.size();
          }
          p = put(p, tr, g.view, r.view, tables, gi, ri);
        }
      }
      p = put(p, tt, g.view, r.view, tables, gi, -1);
    }
    off[n_groups] = p - base;
  }
  keep.release();
  if (_PyBytes_Resize(&text, static_cast<py::ssize_t>(p - base)) != 0) throw py::error_already_set();
  return py::make_tuple(py::reinterpret_steal<py::object>(text), offsets);
}

py::str json_number(double x) {
  char buf[kMaxNumber];
  return py::str(buf, static_cast<std::size_t>(put_number(buf, x) - buf));
}

}  // namespace

void bind_json(py::module_& m) {
  m.def("format_messages", &format_messages, py::arg("head"), py::arg("row") = "",
        py::arg("tail") = "", py::kw_only(), py::arg("group_columns") = py::list(),
        py::arg("row_columns") = py::list(), py::arg("row_starts") = py::none(),
        py::arg("separator") = ",",
        "Many messages from templates and columns (bytes of all, offsets of each: message g is "
        "text[offsets[g]:offsets[g + 1]]). Message g: head, then the row template for each row "
        "row_starts[g] .. row_starts[g + 1] - 1 joined by separator, then tail. '{$k}' is group "
        "column k, '{@k}' row column k. Float columns to ten significant digits, as "
        "repr(float('%.10g' % x)) writes them (null if not finite), "
        "integer columns as integers, (indices, strings) columns as the strings picked.");
  m.def("json_number", &json_number, py::arg("x"),
        "x as format_messages writes it: repr(float('%.10g' % x)) for a finite float, 'null' "
        "otherwise.");
}
