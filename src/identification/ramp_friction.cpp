#include "rehab/identification/ramp_friction.hpp"

#include <ceres/ceres.h>

#include <algorithm>
#include <cmath>

#include "rehab/core/error.hpp"

namespace rehab::identification {
namespace {

// Parameter block: [Fc+, dS+, vs+, Fv+, Fc-, dS-, vs-, Fv-, kappa].
struct RampResidual {
  RampResidual(double v, double r, double g) : v_(v), r_(r), g_(g) {}
  template <typename T>
  bool operator()(const T* const x, T* res) const {
    const int o = v_ > 0.0 ? 0 : 4;
    const T s = T(v_ > 0.0 ? 1.0 : -1.0);
    const T ratio = T(v_) / x[o + 2];
    const T model = s * (x[o] + x[o + 1] * exp(-ratio * ratio)) + x[o + 3] * T(v_) + x[8] * T(g_);
    res[0] = T(r_) - model;
    return true;
  }
  double v_, r_, g_;
};

}  // namespace

IdentifiedFriction IdentifiedFriction::zero(int n) {
  IdentifiedFriction f;
  for (VecJ* v : {&f.stiction_pos, &f.viscous_pos, &f.stiction_neg, &f.viscous_neg,
                  &f.stribeck_excess_pos, &f.stribeck_excess_neg, &f.gravity_error})
    v->setZero(n);
  f.stribeck_velocity_pos.setConstant(n, 0.05);
  f.stribeck_velocity_neg.setConstant(n, 0.05);
  return f;
}

double IdentifiedFriction::torque(int j, double v, double deadband) const {
  const double a = std::abs(v);
  if (!(a > deadband)) return 0.0;  // lambda = |sgn v| = 0 (NaN also lands here)
  const double lambda = deadband > 0.0 ? std::min((a - deadband) / deadband, 1.0) : 1.0;
  // Ugurlu eq. (9)-(12): mu1 (s+ + Fv+ v) - mu2 (s- - Fv- v).
  if (v > 0.0) return lambda * (stiction_pos[j] + viscous_pos[j] * v);
  return -lambda * (stiction_neg[j] - viscous_neg[j] * v);
}

double IdentifiedFriction::fitted(int j, double v) const {
  if (v > 0.0) {
    const double r = v / stribeck_velocity_pos[j];
    return stiction_pos[j] + stribeck_excess_pos[j] * std::exp(-r * r) + viscous_pos[j] * v;
  }
  if (v < 0.0) {
    const double r = v / stribeck_velocity_neg[j];
    return -(stiction_neg[j] + stribeck_excess_neg[j] * std::exp(-r * r)) + viscous_neg[j] * v;
  }
  return 0.0;
}

JointFit fit_ramp_friction(const std::vector<RampSample>& samples) {
  // Start: a linear least-squares line per direction (gravity error 0), then the full model.
  double x[9] = {0, 0, 0.05, 0, 0, 0, 0.05, 0, 0};
  for (int dir = 0; dir < 2; ++dir) {
    double n = 0, sv = 0, sr = 0, svv = 0, svr = 0;
    for (const auto& s : samples) {
      if ((dir == 0) != (s.v > 0.0) || s.v == 0.0) continue;
      const double a = std::abs(s.v), r = std::abs(s.residual);
      n += 1;
      sv += a;
      sr += r;
      svv += a * a;
      svr += a * r;
    }
    if (n < 10) throw RunFailure("friction ramp: too few steady samples in one direction");
    const double det = n * svv - sv * sv;
    const double slope = det > 0 ? (n * svr - sv * sr) / det : 0.0;
    x[4 * dir] = std::max((sr - slope * sv) / n, 0.0);
    x[4 * dir + 3] = std::max(slope, 0.0);
  }
  ceres::Problem problem;
  for (const auto& s : samples) {
    if (s.v == 0.0) continue;
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<RampResidual, 1, 9>(
                                 new RampResidual(s.v, s.residual, s.g_model)),
                             nullptr, x);
  }
  for (int o : {0, 4}) {
    problem.SetParameterLowerBound(x, o, 0.0);
    problem.SetParameterLowerBound(x, o + 1, 0.0);
    problem.SetParameterLowerBound(x, o + 2, 1e-3);
    problem.SetParameterUpperBound(x, o + 2, 1.0);
    problem.SetParameterLowerBound(x, o + 3, 0.0);
  }
  problem.SetParameterLowerBound(x, 8, -0.5);
  problem.SetParameterUpperBound(x, 8, 0.5);
  ceres::Solver::Options opt;
  opt.linear_solver_type = ceres::DENSE_QR;
  opt.max_num_iterations = 200;
  opt.function_tolerance = 1e-12;
  opt.parameter_tolerance = 1e-12;
  opt.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(opt, &problem, &summary);
  if (!summary.IsSolutionUsable()) throw RunFailure("friction ramp: the fit did not converge");
  JointFit f;
  f.stiction_pos = x[0];
  f.excess_pos = x[1];
  f.vs_pos = x[2];
  f.viscous_pos = x[3];
  f.stiction_neg = x[4];
  f.excess_neg = x[5];
  f.vs_neg = x[6];
  f.viscous_neg = x[7];
  f.gravity_error = x[8];
  f.rms_residual = std::sqrt(2.0 * summary.final_cost / std::max<size_t>(samples.size(), 1));
  return f;
}

IdentifiedFriction to_identified(const std::vector<JointFit>& fits) {
  const int n = static_cast<int>(fits.size());
  IdentifiedFriction r = IdentifiedFriction::zero(n);
  for (int j = 0; j < n; ++j) {
    const auto& f = fits[j];
    r.stiction_pos[j] = f.stiction_pos;
    r.viscous_pos[j] = f.viscous_pos;
    r.stiction_neg[j] = f.stiction_neg;
    r.viscous_neg[j] = f.viscous_neg;
    r.stribeck_excess_pos[j] = f.excess_pos;
    r.stribeck_excess_neg[j] = f.excess_neg;
    r.stribeck_velocity_pos[j] = f.vs_pos;
    r.stribeck_velocity_neg[j] = f.vs_neg;
    r.gravity_error[j] = f.gravity_error;
  }
  return r;
}

}  // namespace rehab::identification
