#include "rehab/task/ball_game.hpp"

#include <cmath>

namespace rehab::task {

void BallGame::reset(double z, double zd, double paddle, double paddle_velocity) {
  t_ = 0.0;
  z_ = z;
  zd_ = zd;
  paddle_ = paddle;
  impacts_ = 0;
  t_impact_ = pre_ = post_ = apex_ = 0.0;
  paddle_velocity_at_impact_ = paddle_velocity;
}

bool BallGame::step(double dt, double paddle) {
  const double g = p_.gravity;
  const double pd = (paddle - paddle_) / dt;  // the paddle's velocity over the step
  // Gap ball - paddle over the step: d(s) = d0 + (zd - pd) s - g s^2 / 2, s in [0, dt].
  const double d0 = z_ - paddle_;
  const double rel = zd_ - pd;
  bool hit = false;
  double s = dt;
  // The first s in (0, dt] where the gap closes while the ball comes down onto the paddle: the
  // larger root of -g/2 s^2 + rel s + d0 = 0 (d0 >= 0).
  const double disc = rel * rel + 2.0 * g * d0;
  if (d0 >= 0.0 && disc >= 0.0) {
    const double root = (rel + std::sqrt(disc)) / g;
    if (root > 0.0 && root <= dt) {
      s = root;
      hit = true;
    }
  } else if (d0 < 0.0 && rel < 0.0) {  // already below (a step started in contact): hit now
    s = 0.0;
    hit = true;
  }
  // Flight to s (eq. 1).
  z_ += zd_ * s - 0.5 * g * s * s;
  zd_ -= g * s;
  if (hit) {
    const double mb = p_.ball_mass, mp = p_.paddle_mass, a = p_.restitution;
    pre_ = zd_;
    post_ = ((mb - a * mp) * zd_ + (1.0 + a) * mp * pd) / (mb + mp);  // eq. (2)
    zd_ = post_;
    z_ = paddle_ + pd * s;  // on the paddle
    ++impacts_;
    t_impact_ = t_ + s;
    paddle_velocity_at_impact_ = pd;
    apex_ = z_ + (post_ > 0.0 ? post_ * post_ / (2.0 * g) : 0.0);
    // The rest of the step in flight. At most one impact per step: after it the ball leaves
    // the paddle (alpha > 0) or, slower than the paddle, rests on it (below).
    const double rest = dt - s;
    z_ += zd_ * rest - 0.5 * g * rest * rest;
    zd_ -= g * rest;
    if (z_ < paddle) {  // resting on (or pushed by) the paddle
      z_ = paddle;
      zd_ = pd;
    }
  }
  paddle_ = paddle;
  t_ += dt;
  return hit;
}

}  // namespace rehab::task
