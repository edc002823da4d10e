#include "rehab/metrics/tracking.hpp"

#include <algorithm>

namespace rehab::metrics {

TrackingReport tracking_errors(const core::TrialLog& log, int col_t, int col_err,
                               const std::vector<task::Segment>& segments) {
  TrackingReport rep;
  double sum_all = 0.0;
  size_t count_all = 0;
  for (const auto& seg : segments) {
    SegmentError se{seg.name, 0.0, 0.0};
    double sum = 0.0;
    size_t count = 0;
    for (size_t r = 0; r < log.rows(); ++r) {
      const double t = log.at(r, col_t);
      if (t < seg.t_begin || t >= seg.t_end) continue;
      const double e = log.at(r, col_err);
      sum += e;
      ++count;
      se.max = std::max(se.max, e);
    }
    se.mean = count ? sum / count : 0.0;
    sum_all += sum;
    count_all += count;
    rep.max = std::max(rep.max, se.max);
    rep.segments.push_back(se);
  }
  rep.mean = count_all ? sum_all / count_all : 0.0;
  return rep;
}

}  // namespace rehab::metrics
