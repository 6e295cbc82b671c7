// ringleader: a tiny, allocation-free stack machine for force programs (the leader's desired
// force of eq. (10), or a robot's own desired force as in Example 2). The bytecode is compiled and
// validated by python/ringleader/expr.py; the format is in docs/design.md.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>

#include "ringleader/types.hpp"

namespace ringleader {

enum class Op : std::int32_t {
  kConst = 0, kVar = 1, kAdd = 2, kSub = 3, kMul = 4, kDiv = 5, kPow = 6, kNeg = 7,
  kSin = 8, kCos = 9, kTan = 10, kExp = 11, kLog = 12, kSqrt = 13, kAbs = 14,
};

/// One force-program component: at most kMaxCode instructions, stack depth at most kMaxStack.
/// A class: its instructions are private and only constant() and assign() (which validates them)
/// write them, so eval() never runs a program that reads outside its stack or its variables.
/// The default is the empty program, which evaluates to 0.
template <class S>
class Program {
 public:
  static constexpr int kMaxCode = RINGLEADER_MAX_PROGRAM_CODE;
  static constexpr int kMaxStack = RINGLEADER_MAX_PROGRAM_STACK;
  struct Instr {
    Op op{Op::kConst};
    S arg{0};
  };

  /// The constant program c.
  static Program constant(S c) {
    Program p;
    p.code_[0] = {Op::kConst, c};
    p.size_ = 1;
    return p;
  }

  /// Number of instructions (0 for the empty program).
  int size() const { return size_; }

  /// Load ops/args; validates opcodes, variable numbers and the stack depth. Returns false (and
  /// leaves *this unchanged) if the program is invalid.
  bool assign(const std::int32_t* ops, const S* args, int n) {
    if (n < 1 || n > kMaxCode) return false;
    int depth = 0;
    for (int i = 0; i < n; ++i) {
      const std::int32_t o = ops[i];
      if (o < 0 || o > 14) return false;
      if (o == 0 || o == 1) {
        if (o == 1 && !(args[i] >= S(0) && args[i] <= S(4) && args[i] == std::floor(args[i])))
          return false;
        if (++depth > kMaxStack) return false;
      } else if (o >= 2 && o <= 6) {
        if (depth < 2) return false;
        --depth;
      } else if (depth < 1) {
        return false;
      }
    }
    if (depth != 1) return false;
    for (int i = 0; i < n; ++i) code_[static_cast<std::size_t>(i)] = {static_cast<Op>(ops[i]), args[i]};
    size_ = n;
    return true;
  }

  /// Evaluate with vars = {x, y, vx, vy, t}. A non-finite result gives 0 and kExpressionNonFinite.
  S eval(const S (&vars)[5], Status& st) const {
    using std::abs; using std::cos; using std::exp; using std::log; using std::pow;
    using std::sin; using std::sqrt; using std::tan;
    S stack[kMaxStack];
    int sp = 0;
    for (int i = 0; i < size_; ++i) {
      const Instr& in = code_[static_cast<std::size_t>(i)];
      switch (in.op) {
        case Op::kConst: stack[sp++] = in.arg; break;
        case Op::kVar: stack[sp++] = vars[static_cast<int>(in.arg)]; break;
        case Op::kAdd: --sp; stack[sp - 1] = stack[sp - 1] + stack[sp]; break;
        case Op::kSub: --sp; stack[sp - 1] = stack[sp - 1] - stack[sp]; break;
        case Op::kMul: --sp; stack[sp - 1] = stack[sp - 1] * stack[sp]; break;
        case Op::kDiv: --sp; stack[sp - 1] = stack[sp - 1] / stack[sp]; break;
        case Op::kPow: --sp; stack[sp - 1] = pow(stack[sp - 1], stack[sp]); break;
        case Op::kNeg: stack[sp - 1] = -stack[sp - 1]; break;
        case Op::kSin: stack[sp - 1] = sin(stack[sp - 1]); break;
        case Op::kCos: stack[sp - 1] = cos(stack[sp - 1]); break;
        case Op::kTan: stack[sp - 1] = tan(stack[sp - 1]); break;
        case Op::kExp: stack[sp - 1] = exp(stack[sp - 1]); break;
        case Op::kLog: stack[sp - 1] = log(stack[sp - 1]); break;
        case Op::kSqrt: stack[sp - 1] = sqrt(stack[sp - 1]); break;
        case Op::kAbs: stack[sp - 1] = abs(stack[sp - 1]); break;
      }
    }
    const S r = size_ > 0 ? stack[0] : S(0);
    if (!std::isfinite(r)) {
      st |= kExpressionNonFinite;
      return S(0);
    }
    return r;
  }

 private:
  std::array<Instr, kMaxCode> code_{};
  int size_{0};
};

/// A 2-D force program: one Program per axis.
template <class S>
struct ForceProgram {
  Program<S> fx{Program<S>::constant(S(0))};
  Program<S> fy{Program<S>::constant(S(0))};

  Vec2<S> eval(const Vec2<S>& p, const Vec2<S>& v, S t, Status& st) const {
    const S vars[5] = {p.x(), p.y(), v.x(), v.y(), t};
    return Vec2<S>(fx.eval(vars, st), fy.eval(vars, st));
  }
};

}  // namespace ringleader
