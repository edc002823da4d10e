#include "rehab/human/subject.hpp"

namespace rehab::human {
SubjectParams SubjectParams::from_params(const core::ParamTree& p, int m) {
  SubjectParams s;
  s.stiffness = to_eigen<VecT>(p.numbers_or_one("subject.stiffness_n_per_m", m));
  s.damping = to_eigen<VecT>(p.numbers_or_one("subject.damping_ns_per_m", m));
  for (int i = 0; i < m; ++i) {
    if (!(s.stiffness[i] >= 0)) p.fail("subject.stiffness_n_per_m", "must be >= 0");
    if (!(s.damping[i] >= 0)) p.fail("subject.damping_ns_per_m", "must be >= 0");
  }
  // Optional: no mass added at the handle when the file does not state one.
  s.hand_mass = p.has("subject.hand_mass_kg") ? p.non_negative("subject.hand_mass_kg") : 0.0;
  return s;
}

EndpointSubject::EndpointSubject(const SubjectParams& p, Intent intent, Mode mode)
    : p_(p), intent_(std::move(intent)), mode_(mode) {
  const int m = static_cast<int>(p.stiffness.size());
  x_int_.setZero(m);
  xd_int_.setZero(m);
  f_vol_.setZero(m);
  f_.setZero(m);
}

EndpointSubject EndpointSubject::holding_still(const SubjectParams& p, const VecT& x0) {
  return EndpointSubject(p, [x0](double, VecT& x, VecT& xd, VecT& f) {
    x = x0;
    xd.setZero(x0.size());
    f.setZero(x0.size());
  });
}

EndpointSubject EndpointSubject::pushing(const SubjectParams& p,
                                         std::function<void(double, VecT&)> profile) {
  const int m = static_cast<int>(p.stiffness.size());
  return EndpointSubject(
      p,
      [profile, m](double t, VecT& x, VecT& xd, VecT& f) {
        x.setZero(m);
        xd.setZero(m);
        profile(t, f);
      },
      Mode::kPush);
}

const VecT& EndpointSubject::force(double t, const sim::Truth& truth) {
  intent_(t, x_int_, xd_int_, f_vol_);
  if (mode_ == Mode::kPush) {
    f_ = f_vol_ - p_.damping.cwiseProduct(truth.ee_velocity);
  } else {
    f_ = p_.stiffness.cwiseProduct(x_int_ - truth.ee_position) +
         p_.damping.cwiseProduct(xd_int_ - truth.ee_velocity) + f_vol_;
  }
  return f_;
}

}  // namespace rehab::human
