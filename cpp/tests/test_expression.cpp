// Behaviour of expression.hpp: validation of force programs and their evaluation.
#include <cmath>
#include <cstdint>
#include <type_traits>
#include <vector>

#include "check.hpp"
#include "ringleader/expression.hpp"

using namespace ringleader;

namespace {

// Not an aggregate: only constant() and assign() (validated) write a program's instructions.
static_assert(!std::is_aggregate<Program<float>>::value, "");
static_assert(!std::is_aggregate<Program<double>>::value, "");

template <class S>
struct Code {
  std::vector<std::int32_t> ops;
  std::vector<S> args;
  Code& op(std::int32_t o, S a = S(0)) {
    ops.push_back(o);
    args.push_back(a);
    return *this;
  }
  bool load(Program<S>& p) const { return p.assign(ops.data(), args.data(), static_cast<int>(ops.size())); }
};

template <class S>
S eval(const Program<S>& p, S x, S y, S vx, S vy, S t, Status& st) {
  const S vars[5] = {x, y, vx, vy, t};
  return p.eval(vars, st);
}

template <class S>
void validation() {
  Program<S> p;
  // A valid program first, so we can see failures leave it unchanged: 7.
  CHECK(Code<S>().op(0, S(7)).load(p));
  const auto still_seven = [&]() {
    Status st = kOk;
    return eval(p, S(0), S(0), S(0), S(0), S(0), st) == S(7) && p.size() == 1 && st == kOk;
  };
  CHECK(!Code<S>().op(15).load(p));                             // bad opcode
  CHECK(!Code<S>().op(0, S(1)).op(-1).load(p));                 // bad opcode
  CHECK(!Code<S>().op(1, S(5)).load(p));                        // var 5
  CHECK(!Code<S>().op(1, S(-1)).load(p));                       // var -1
  CHECK(!Code<S>().op(1, S(1.5)).load(p));                      // var 1.5
  CHECK(!Code<S>().op(0, S(1)).op(2).load(p));                  // ADD with one operand
  CHECK(!Code<S>().op(8).load(p));                              // SIN on an empty stack
  CHECK(!Code<S>().op(0, S(1)).op(0, S(2)).load(p));            // final depth 2
  CHECK(!Code<S>().load(p));                                    // empty
  CHECK(still_seven());
  // Depth: 16 pushes then 15 adds is fine; 17 pushes is not.
  Code<S> d16, d17;
  for (int i = 0; i < 16; ++i) d16.op(0, S(1));
  for (int i = 0; i < 15; ++i) d16.op(2);
  for (int i = 0; i < 17; ++i) d17.op(0, S(1));
  for (int i = 0; i < 16; ++i) d17.op(2);
  CHECK(!d17.load(p));
  CHECK(still_seven());
  CHECK(d16.load(p));
  Status st = kOk;
  CHECK(eval(p, S(0), S(0), S(0), S(0), S(0), st) == S(16));
  // Size: 64 instructions is fine, 65 is not.
  Code<S> c64, c65;
  c64.op(0, S(0));
  for (int i = 0; i < 63; ++i) c64.op(7);  // 63 negations
  c65.op(0, S(0));
  for (int i = 0; i < 64; ++i) c65.op(7);
  CHECK(c64.ops.size() == 64 && c65.ops.size() == 65);
  CHECK(Code<S>().op(0, S(7)).load(p));
  CHECK(!c65.load(p));
  CHECK(still_seven());
  CHECK(c64.load(p));
  CHECK(p.size() == 64);
  CHECK(st == kOk);
}

template <class S>
void evaluation() {
  const bool dbl = std::is_same<S, double>::value;
  const S tol = dbl ? S(1e-14) : S(1e-6);
  Program<S> p;
  // 8 * sin(x / 4)   (Scenario 1's leader force)
  CHECK(Code<S>().op(0, S(8)).op(1, S(0)).op(0, S(4)).op(5).op(8).op(4).load(p));
  for (int k = -20; k <= 20; ++k) {
    const S x = S(k) * S(0.77);
    Status st = kOk;
    CHECK_NEAR(eval(p, x, S(9), S(9), S(9), S(9), st), S(8) * std::sin(x / S(4)), tol * 8);
    CHECK(st == kOk);
  }
  // Every opcode against std, on (x, y, vx, vy, t) = (0.3, -1.2, 2.5, 0.7, 4).
  const S x = S(0.3), y = S(-1.2), vx = S(2.5), vy = S(0.7), t = S(4);
  struct Case {
    Code<S> code;
    S expect;
  };
  std::vector<Case> cases;
  cases.push_back({Code<S>().op(1, S(0)).op(1, S(1)).op(2), x + y});
  cases.push_back({Code<S>().op(1, S(2)).op(1, S(3)).op(3), vx - vy});
  cases.push_back({Code<S>().op(1, S(4)).op(1, S(1)).op(4), t * y});
  cases.push_back({Code<S>().op(1, S(1)).op(1, S(4)).op(5), y / t});
  cases.push_back({Code<S>().op(1, S(2)).op(1, S(3)).op(6), std::pow(vx, vy)});
  cases.push_back({Code<S>().op(1, S(1)).op(7), -y});
  cases.push_back({Code<S>().op(1, S(2)).op(8), std::sin(vx)});
  cases.push_back({Code<S>().op(1, S(2)).op(9), std::cos(vx)});
  cases.push_back({Code<S>().op(1, S(0)).op(10), std::tan(x)});
  cases.push_back({Code<S>().op(1, S(3)).op(11), std::exp(vy)});
  cases.push_back({Code<S>().op(1, S(4)).op(12), std::log(t)});
  cases.push_back({Code<S>().op(1, S(2)).op(13), std::sqrt(vx)});
  cases.push_back({Code<S>().op(1, S(1)).op(14), std::abs(y)});
  // Order of operands: (x - t) / (vx * 2)
  cases.push_back({Code<S>().op(1, S(0)).op(1, S(4)).op(3).op(1, S(2)).op(0, S(2)).op(4).op(5),
                   (x - t) / (vx * S(2))});
  for (const Case& c : cases) {
    CHECK(c.code.load(p));
    Status st = kOk;
    CHECK_NEAR(eval(p, x, y, vx, vy, t, st), c.expect, tol * 10);
    CHECK(st == kOk);
  }
  // ForceProgram: one program per axis, variables in the documented order.
  ForceProgram<S> fp;
  CHECK(Code<S>().op(0, S(8)).load(fp.fx));
  CHECK(Code<S>().op(0, S(8)).op(1, S(0)).op(0, S(4)).op(5).op(8).op(4).load(fp.fy));
  Status st = kOk;
  const Vec2<S> f = fp.eval(Vec2<S>(S(2), S(1)), Vec2<S>(S(0), S(0)), S(0), st);
  CHECK(f.x() == S(8));
  CHECK_NEAR(f.y(), S(8) * std::sin(S(0.5)), tol * 8);
  // Default ForceProgram: zero.
  const ForceProgram<S> zero;
  CHECK(zero.eval(Vec2<S>(S(2), S(1)), Vec2<S>(S(3), S(4)), S(5), st) == Vec2<S>::Zero());
  CHECK(st == kOk);
}

template <class S>
void non_finite() {
  Program<S> p;
  Status st = kOk;
  CHECK(Code<S>().op(0, S(1)).op(1, S(0)).op(5).load(p));  // 1 / x
  CHECK(eval(p, S(0), S(0), S(0), S(0), S(0), st) == S(0));
  CHECK((st & kExpressionNonFinite) != 0);
  st = kOk;
  CHECK(eval(p, S(2), S(0), S(0), S(0), S(0), st) == S(0.5));
  CHECK(st == kOk);
  CHECK(Code<S>().op(1, S(0)).op(1, S(0)).op(5).load(p));  // 0 / 0
  CHECK(eval(p, S(0), S(0), S(0), S(0), S(0), st) == S(0));
  CHECK((st & kExpressionNonFinite) != 0);
  st = kOk;
  CHECK(Code<S>().op(0, S(-1)).op(12).load(p));  // log(-1)
  CHECK(eval(p, S(0), S(0), S(0), S(0), S(0), st) == S(0));
  CHECK((st & kExpressionNonFinite) != 0);
  st = kOk;
  CHECK(Code<S>().op(0, S(-4)).op(13).load(p));  // sqrt(-4)
  CHECK(eval(p, S(0), S(0), S(0), S(0), S(0), st) == S(0));
  CHECK((st & kExpressionNonFinite) != 0);
  st = kOk;
  CHECK(Code<S>().op(0, S(1000)).op(11).load(p));  // exp(1000) overflows
  CHECK(eval(p, S(0), S(0), S(0), S(0), S(0), st) == S(0));
  CHECK((st & kExpressionNonFinite) != 0);
  // In a ForceProgram only the bad component is zeroed.
  ForceProgram<S> fp;
  CHECK(Code<S>().op(0, S(0)).op(12).load(fp.fx));  // log 0 = -inf
  CHECK(Code<S>().op(0, S(3)).load(fp.fy));
  st = kOk;
  const Vec2<S> f = fp.eval(Vec2<S>(S(1), S(1)), Vec2<S>(S(1), S(1)), S(0), st);
  CHECK(f == Vec2<S>(S(0), S(3)));
  CHECK((st & kExpressionNonFinite) != 0);
}

template <class S>
void run() {
  validation<S>();
  evaluation<S>();
  non_finite<S>();
}

}  // namespace

int main() {
  run<double>();
  run<float>();
  TEST_MAIN_END();
}
