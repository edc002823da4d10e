// Tracking metrics over logged episodes: mean and maximum of the position-error norm per segment
// (Zollo 2011, Table 1 reports the mean per clock target).
#pragma once

#include <vector>

#include "rehab/core/trial_log.hpp"
#include "rehab/task/exercise.hpp"

namespace rehab::metrics {

struct SegmentError {
  std::string name;
  double mean = 0.0;  ///< [m]
  double max = 0.0;   ///< [m]
};

struct TrackingReport {
  std::vector<SegmentError> segments;
  double mean = 0.0;  ///< mean over all samples of all segments [m]
  double max = 0.0;   ///< [m]
};

/// Error statistics of column `col_err` over each segment [t_begin, t_end).
TrackingReport tracking_errors(const core::TrialLog& log, int col_t, int col_err,
                               const std::vector<task::Segment>& segments);

}  // namespace rehab::metrics
