// A consumer of the C++ core (used by both consumer projects): one controller step.
#include <cmath>
#include <cstdio>

#include <ringleader/controller.hpp>

int main() {
  ringleader::Controller<float, 4> ctl;
  ringleader::ControllerParams<float> p;
  if (ctl.set_params(p) != ringleader::kOk) return 1;
  ringleader::BodyState<float> self;
  self.p = ringleader::Vec2<float>(4.0f, 0.0f);
  const ringleader::Status st =
      ctl.update(self, 0.0f, ringleader::Vec2<float>::Zero(), nullptr, 0, nullptr, 0);
  const float fx = ctl.force().x();  // -ks (|d|^2 - alpha^2) d = -100 * 7 * 4
  std::printf("consumer: status %u, force x %g\n", static_cast<unsigned>(st), static_cast<double>(fx));
  return (st == ringleader::kOk && std::fabs(fx + 2800.0f) < 1e-3f) ? 0 : 1;
}
