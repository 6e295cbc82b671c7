// The cost of the safety filter (safety.hpp, qp2.hpp), side by side in one run:
//  1. the two-variable program's solve at 8 / 32 / 64 rows (random polygons of half-planes, the
//     nominal point outside: the filter's binding case), ns per solve;
//  2. the robot node's tick (node.hpp, double, 20 sub-steps per tick) with 15 peers, the filter
//     off, on but not binding (peers far), and on and binding (peers closer than
//     min_separation), us per tick and the ratio to off.
// Rounds interleave the variants so that the machine's drift hits them alike; the median round
// is reported. Built by ctest's CMake (cpp/tests/CMakeLists.txt, target bench_safety; not a test):
//   cmake --build build/ctest --target bench_safety && build/ctest/cpp/tests/bench_safety \
//       benchmarks/results/bench_safety.json
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "ringleader/node.hpp"
#include "ringleader/qp2.hpp"

using namespace ringleader;

namespace {

double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

volatile double sink = 0;

template <int Rows>
double qp_ns(int rounds) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> U(-1, 1);
  constexpr int kProblems = 256;
  std::vector<Qp2<double, Rows>> qps(kProblems);
  std::vector<Vec2<double>> u0(kProblems);
  for (int k = 0; k < kProblems; ++k) {
    for (int i = 0; i < Rows; ++i) {
      const double th = 3.14159265 * (U(rng) + 1);
      qps[static_cast<std::size_t>(k)].add(Vec2<double>(std::cos(th), std::sin(th)),
                                           -(0.5 + 0.5 * (U(rng) + 1) / 2));
    }
    u0[static_cast<std::size_t>(k)] = Vec2<double>(3 * U(rng), 3 * U(rng));
  }
  std::vector<double> per;
  for (int r = 0; r < rounds; ++r) {
    const double t0 = now();
    for (int rep = 0; rep < 20; ++rep)
      for (int k = 0; k < kProblems; ++k) {
        Vec2<double> u;
        qps[static_cast<std::size_t>(k)].solve(u0[static_cast<std::size_t>(k)], u);
        sink = sink + u.x();
      }
    per.push_back((now() - t0) / (20.0 * kProblems) * 1e9);
  }
  return median(per);
}

using BenchNode = Node<double, 64, 16, 128>;

NodeParams<double> node_params(int id, double min_sep) {
  NodeParams<double> p;
  p.id = id;
  p.controller.formation.alpha = 2;
  p.controller.formation.kr = 1;
  p.controller.ks = 1;
  p.controller.q = 1;
  p.controller.max_force = 50;
  p.leader.program.fx = Program<double>::constant(0);
  p.leader.program.fy = Program<double>::constant(0);
  p.dt = 0.001;
  p.period = 0.02;
  p.max_id = 64;
  p.robot.safety.min_separation = min_sep;
  return p;
}

// One node, 15 peers on a circle (or half of one) of radius `radius` around it (their messages fed each tick);
// us per tick.
struct TickBench {
  BenchNode node;
  std::vector<std::vector<unsigned char>> msgs;
  double t = 0;
  std::uint32_t seq = 0;
  double radius;
  Status flags = kOk;

  bool half;
  TickBench(double min_sep, double r, bool h = false) : radius(r), half(h) {
    node.configure(node_params(1, min_sep));
    BodyState<double> self, lead;
    node.start(self, lead, false);
  }
  double run(int ticks) {
    unsigned char out[wire::kStateSize];
    const double t0 = now();
    for (int k = 0; k < ticks; ++k) {
      ++seq;
      for (int j = 0; j < 15; ++j) {
        wire::StateMsg m;
        m.id = static_cast<std::uint16_t>(j + 2);
        m.incarnation = 1;
        m.seq = seq;
        m.t = t;
        const double a = (half ? 3.14159265 : 2 * 3.14159265) * j / 15;
        m.x = node.state().p.x() + radius * std::cos(a);  // around wherever the robot is
        m.y = node.state().p.y() + radius * std::sin(a);
        m.vx = -0.1 * std::cos(a);
        m.vy = -0.1 * std::sin(a);
        m.q = 1;
        m.r_min = 1e300;
        unsigned char b[wire::kStateSize];
        wire::encode(m, b);
        node.receive(b, sizeof b, m.id, t);
      }
      flags |= node.tick(t, true, 0.0, out);
      sink = sink + node.state().p.x();
      t += 0.02;
    }
    return (now() - t0) / ticks * 1e6;
  }
};

}  // namespace

int main(int argc, char** argv) {
  const int rounds = 15;
  const double q8 = qp_ns<8>(rounds), q32 = qp_ns<32>(rounds), q64 = qp_ns<64>(rounds);
  std::printf("QP solve (ns): 8 rows %.0f, 32 rows %.0f, 64 rows %.0f\n", q8, q32, q64);

  TickBench off(0.0, 3.0), far(0.5, 3.0), binding(0.5, 0.45, true);
  std::vector<double> a, b, c;
  for (int r = 0; r < rounds; ++r) {
    a.push_back(off.run(100));
    b.push_back(far.run(100));
    c.push_back(binding.run(100));
  }
  const double ta = median(a), tb = median(b), tc = median(c);
  std::printf("node tick, 15 peers, 20 sub-steps (us): filter off %.2f, on (not binding) %.2f "
              "(x%.2f), on (binding) %.2f (x%.2f)\n",
              ta, tb, tb / ta, tc, tc / ta);
  std::printf("flags: not binding active %d infeasible %d; binding active %d infeasible %d\n",
              (far.flags & kSafetyActive) != 0, (far.flags & kSafetyInfeasible) != 0,
              (binding.flags & kSafetyActive) != 0, (binding.flags & kSafetyInfeasible) != 0);
  if (argc > 1) {
    FILE* f = std::fopen(argv[1], "w");
    if (f == nullptr) {
      std::fprintf(stderr, "bench_safety: cannot write %s\n", argv[1]);
      return 2;
    }
    std::fprintf(f,
                 "{\n  \"qp_solve_ns\": {\"8\": %.1f, \"32\": %.1f, \"64\": %.1f},\n"
                 "  \"node_tick_us\": {\"peers\": 15, \"sub_steps\": 20, \"off\": %.3f, "
                 "\"on_not_binding\": %.3f, \"on_binding\": %.3f},\n"
                 "  \"ratio_to_off\": {\"on_not_binding\": %.3f, \"on_binding\": %.3f},\n"
                 "  \"rounds\": %d\n}\n",
                 q8, q32, q64, ta, tb, tc, tb / ta, tc / ta, rounds);
    std::fclose(f);
  }
  return 0;
}
