// The one percentile of the project's reports (formation eval, the sweep, the analytic
// controller's report), so that "p95" means the same number everywhere.
//
// Linear interpolation between the closest ranks, numpy's default (method="linear"): of the n
// values sorted ascending, x[0..n-1], the q-quantile sits at the fractional index h = (n - 1) q,
// between x[floor(h)] and x[floor(h) + 1]. q = 0 is the minimum, q = 1 the maximum, q = 0.5 the
// median (the mean of the middle two for even n). The interpolation is numpy's too (a + (b - a) t
// below t = 0.5, b - (b - a)(1 - t) from there): exact at both ends and monotone in q.
#pragma once

#include <optional>
#include <vector>

namespace formation {

// The q-quantile (q in [0, 1]) of values, in any order; NaN when a value is NaN (as numpy);
// nothing when values is empty. Throws std::invalid_argument for q outside [0, 1].
std::optional<double> percentile(std::vector<double> values, double q);

}  // namespace formation
