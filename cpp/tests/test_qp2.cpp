// Behaviour of qp2.hpp: the nearest admissible point of a polygon of half-planes, against an
// oracle of its own: every active set of at most two rows enumerated, the KKT point kept
// (feasible, multipliers >= 0). In two variables the optimum, when the polygon is not empty, has
// such an active set, so the enumeration finds it, and finds none when the polygon is empty.
#include <cmath>
#include <cstdint>
#include <random>
#include <type_traits>

#include <Eigen/LU>

#include "check.hpp"
#include "ringleader/qp2.hpp"

using namespace ringleader;

namespace {

constexpr int kRows = 64;

template <class S>
struct Oracle {
  bool feasible = false;
  Vec2<S> u{Vec2<S>::Zero()};
};

// Brute force in double (the rows as the solver normalised them).
template <class S>
Oracle<double> enumerate(const Qp2<S, kRows>& qp, const Vec2<S>& u0s, double tol) {
  const int m = qp.rows();
  const Eigen::Vector2d u0 = u0s.template cast<double>();
  auto feasible = [&](const Eigen::Vector2d& x) {
    for (int i = 0; i < m; ++i) {
      const Eigen::Vector2d a = qp.normal(i).template cast<double>();
      if (a.dot(x) - double(qp.bound(i)) < -tol) return false;
    }
    return true;
  };
  Oracle<double> best;
  double best_cost = 1e300;
  auto consider = [&](const Eigen::Vector2d& x) {
    if (!feasible(x)) return;
    const double c = (x - u0).squaredNorm();
    if (c < best_cost) {
      best_cost = c;
      best.feasible = true;
      best.u = x;
    }
  };
  consider(u0);
  for (int i = 0; i < m; ++i) {
    const Eigen::Vector2d a = qp.normal(i).template cast<double>();
    const double lam = (double(qp.bound(i)) - a.dot(u0)) / a.squaredNorm();
    if (lam >= 0) consider(u0 + lam * a);  // (|a| = 1 only to float's precision)
  }
  for (int i = 0; i < m; ++i)
    for (int j = i + 1; j < m; ++j) {
      const Eigen::Vector2d a = qp.normal(i).template cast<double>();
      const Eigen::Vector2d b = qp.normal(j).template cast<double>();
      Eigen::Matrix2d N;
      N << a.x(), a.y(), b.x(), b.y();
      if (std::fabs(N.determinant()) < 1e-9) continue;
      const Eigen::Vector2d x =
          N.inverse() * Eigen::Vector2d(double(qp.bound(i)), double(qp.bound(j)));
      // x - u0 = la a + lb b with la, lb >= 0 (KKT)
      const Eigen::Vector2d lam = N.transpose().inverse() * (x - u0);
      if (lam.x() >= -1e-12 && lam.y() >= -1e-12) consider(x);
    }
  return best;
}

template <class S>
void random_problems() {
  const bool dbl = std::is_same<S, double>::value;
  std::mt19937 rng(dbl ? 7 : 11);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  std::uniform_int_distribution<int> M(1, 24);
  int optimal = 0, infeasible = 0, disagree = 0;
  for (int trial = 0; trial < 4000; ++trial) {
    Qp2<S, kRows> qp;
    const int m = trial % 10 == 0 ? 64 : M(rng);
    // Half-planes tangent to a disc around a random centre (mostly non-empty), with some
    // pushed inward to make empty polygons too.
    const Eigen::Vector2d c(U(rng), U(rng));
    for (int i = 0; i < m; ++i) {
      const double th = 3.14159265358979 * (U(rng) + 1.0);
      const Eigen::Vector2d a(std::cos(th), std::sin(th));
      const double r = 0.3 + 0.7 * (U(rng) + 1.0) / 2.0 - (trial % 3 == 0 ? 1.2 : 0.0);
      // a . u >= a . c - r: the disc of radius r around c satisfies it
      CHECK(qp.add(Vec2<S>(S(a.x() * 3), S(a.y() * 3)), S(3 * (a.dot(c) - r))));
    }
    const Vec2<S> u0(S(2 * U(rng)), S(2 * U(rng)));
    Vec2<S> u;
    int act[2], na = 0;
    S lam[2];
    const QpResult res = qp.solve(u0, u, act, &na, lam);
    const double tol = dbl ? 1e-9 : 2e-4;
    const Oracle<double> o = enumerate(qp, u0, 1e-9);  // the oracle exact (in double)
    if (res == QpResult::kOptimal) {
      ++optimal;
      // (relative to |u|: a vertex of two nearly parallel rows far away is ill-conditioned)
      if (!o.feasible ||
          (u.template cast<double>() - o.u).norm() > (dbl ? 1e-8 : 1e-5) * (1 + o.u.norm()))
        ++disagree;
      // The constraints hold at u, and the active ones with multipliers >= 0 reproduce u.
      for (int i = 0; i < qp.rows(); ++i) CHECK(double(qp.slack(i, u)) >= -tol * (1 + double(u.norm())));
      Eigen::Vector2d back = u0.template cast<double>();
      double lam_sum = 0;
      for (int k = 0; k < na; ++k) {
        lam_sum += std::fabs(double(lam[k]));
        CHECK(double(lam[k]) >= -tol);
        back += double(lam[k]) * qp.normal(act[k]).template cast<double>();
      }
      CHECK((back - u.template cast<double>()).norm() <= (dbl ? 1e-12 : 1e-5) * (1 + lam_sum));
    } else {
      CHECK(res == QpResult::kInfeasible);
      ++infeasible;
      CHECK(u == u0);
      if (o.feasible) ++disagree;
    }
  }
  std::printf("%s: %d optimal, %d infeasible, %d disagree with the enumeration\n",
              dbl ? "double" : "float", optimal, infeasible, disagree);
  CHECK(optimal > 1000);
  CHECK(infeasible > 200);
  CHECK(disagree == 0);
}

template <class S>
void crafted() {
  Qp2<S, 8> qp;
  Vec2<S> u;
  // No rows: u0.
  CHECK(qp.solve(Vec2<S>(S(1), S(2)), u) == QpResult::kOptimal);
  CHECK(u == Vec2<S>(S(1), S(2)));
  // u0 already feasible: u0 unchanged, bit for bit.
  CHECK(qp.add(Vec2<S>(S(1), S(0)), S(0)));
  CHECK(qp.solve(Vec2<S>(S(0.25), S(-3)), u) == QpResult::kOptimal);
  CHECK(u == Vec2<S>(S(0.25), S(-3)));
  // x >= 0, y >= 0 from (-1, -2): the corner (0, 0), both active.
  CHECK(qp.add(Vec2<S>(S(0), S(2)), S(0)));
  int act[2], na = 0;
  CHECK(qp.solve(Vec2<S>(S(-1), S(-2)), u, act, &na) == QpResult::kOptimal);
  CHECK_NEAR(u.x(), 0, 1e-6);
  CHECK_NEAR(u.y(), 0, 1e-6);
  CHECK(na == 2);
  // Plus x + y >= 1 (redundant at first): from (-1, -2) the nearest point of the region is
  // (1, 0)? No: the nearest of {x>=0, y>=0, x+y>=1} to (-1,-2) is (1, 0) (distance^2 8) vs
  // (0, 1) (distance^2 10): (1, 0).
  CHECK(qp.add(Vec2<S>(S(1), S(1)), S(1)));
  CHECK(qp.solve(Vec2<S>(S(-1), S(-2)), u) == QpResult::kOptimal);
  CHECK_NEAR(u.x(), 1, 1e-5);
  CHECK_NEAR(u.y(), 0, 1e-5);
  // Contradiction x <= -1 with x >= 0: infeasible, u = u0.
  CHECK(qp.add(Vec2<S>(S(-1), S(0)), S(1)));
  CHECK(qp.solve(Vec2<S>(S(3), S(3)), u) == QpResult::kInfeasible);
  CHECK(u == Vec2<S>(S(3), S(3)));
  // A zero row 0 >= 1 empties the set; 0 >= -1 is dropped.
  qp.reset();
  CHECK(qp.add(Vec2<S>(S(0), S(0)), S(-1)));
  CHECK(qp.rows() == 0);
  CHECK(qp.solve(Vec2<S>(S(1), S(1)), u) == QpResult::kOptimal);
  CHECK(qp.add(Vec2<S>(S(0), S(0)), S(1)));
  CHECK(qp.solve(Vec2<S>(S(1), S(1)), u) == QpResult::kInfeasible);
  // Non-finite rows are refused; a full program refuses more.
  qp.reset();
  CHECK(!qp.add(Vec2<S>(S(NAN), S(0)), S(0)));
  CHECK(!qp.add(Vec2<S>(S(1), S(0)), S(INFINITY)));
  for (int i = 0; i < 8; ++i) CHECK(qp.add(Vec2<S>(S(1), S(i)), S(0)));
  CHECK(!qp.add(Vec2<S>(S(1), S(0)), S(0)));
  CHECK(qp.rows() == 8);
  // Duplicate and parallel rows (degenerate): the same answer as one row.
  qp.reset();
  for (int i = 0; i < 4; ++i) CHECK(qp.add(Vec2<S>(S(0), S(1 + i)), S(1 + i)));  // y >= 1
  CHECK(qp.solve(Vec2<S>(S(5), S(-5)), u) == QpResult::kOptimal);
  CHECK_NEAR(u.x(), 5, 1e-5);
  CHECK_NEAR(u.y(), 1, 1e-5);
}

}  // namespace

int main() {
  crafted<float>();
  crafted<double>();
  random_problems<float>();
  random_problems<double>();
  TEST_MAIN_END();
}
