#include "formation/trainer/sweep_summary.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>

#include "formation/core/percentile.h"
#include "json_fields.h"
#include "json_text.h"

namespace formation::trainer {
namespace {

// A figure in sweep.csv: 6 significant digits; a non-finite one (a diverged run) is null, as in
// sweep.json.
std::string csv_number(double v) {
  if (!std::isfinite(v)) return "null";
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.6g", v);
  return buffer;
}


}  // namespace

Spread spread_of(std::vector<double> values) {
  Spread s;
  s.count = static_cast<int>(values.size());
  if (values.empty()) return s;
  std::sort(values.begin(), values.end());
  // Summed in sorted order: the spread does not depend on the order of --seeds either.
  const double n = static_cast<double>(values.size());
  s.mean = std::accumulate(values.begin(), values.end(), 0.0) / n;
  double squares = 0;
  for (double v : values) squares += (v - s.mean) * (v - s.mean);
  s.std = values.size() > 1 ? std::sqrt(squares / (n - 1)) : 0.0;
  s.min = values.front();
  s.max = values.back();
  s.median = *percentile(values, 0.5);
  return s;
}

const std::vector<SpreadMetric>& spread_metrics() {
  static const std::vector<SpreadMetric> metrics = {
      {"mean_final_error", [](const ControllerFigures& f) { return f.mean_final_error; }},
      {"p95_final_error", [](const ControllerFigures& f) { return f.p95_final_error; }},
      {"fraction_under_0_2", [](const ControllerFigures& f) { return f.fraction_under_0_2; }},
      {"collision_fraction", [](const ControllerFigures& f) { return f.collision_fraction; }},
      {"min_distance", [](const ControllerFigures& f) { return f.min_distance; }},
      {"fraction_in_formation", [](const ControllerFigures& f) { return f.fraction_in_formation; }},
      {"time_to_formation_median",
       [](const ControllerFigures& f) { return f.time_to_formation_median; }},
      {"mean_return", [](const ControllerFigures& f) { return f.mean_return; }},
  };
  return metrics;
}

Spread spread_of_metric(const SweepSummary& summary, const SpreadMetric& metric) {
  const bool is_time = std::string_view(metric.key).starts_with("time_to_formation");
  std::vector<double> values;
  for (const SeedOutcome& run : summary.runs) {
    const double v = metric.of(run.learned);
    if (!std::isfinite(v)) continue;  // a diverged run: not spread, its count tells
    if (is_time && v < 0) continue;   // never in formation: no time to spread
    values.push_back(v);
  }
  return spread_of(std::move(values));
}

// The keys of docs/trainer.md, in that order (tests/trainer/test_json_keys.cpp pins them).
std::string sweep_json(const SweepSummary& summary) {
  nlohmann::ordered_json j;
  j["seeds"] = nlohmann::ordered_json::array();
  for (const SeedOutcome& r : summary.runs) j["seeds"].push_back(r.seed);
  j["config_sha256"] = summary.config_sha256;
  j["eval"] = {{"episodes", summary.eval_episodes}, {"seed", summary.eval_seed}};
  j["runs"] = nlohmann::ordered_json::array();
  for (const SeedOutcome& r : summary.runs) {
    j["runs"].push_back({{"seed", r.seed},
                         {"iteration", r.iteration},
                         {"actor_sha256", r.actor_sha256},
                         {"learned", r.learned}});
  }
  j["spread"] = nlohmann::ordered_json::object();
  for (const SpreadMetric& m : spread_metrics()) {
    j["spread"][m.key] = spread_of_metric(summary, m);
  }
  j["analytic"] = summary.analytic;
  j["analytic_avoidance"] = summary.analytic_avoidance;
  return json_text(j, 2) + "\n";
}

std::string sweep_csv(const SweepSummary& summary) {
  std::string s = "seed,iteration,actor_sha256";
  for (const SpreadMetric& m : spread_metrics()) s += std::string(",") + m.key;
  s += "\n";
  for (const SeedOutcome& r : summary.runs) {
    s += std::to_string(r.seed) + "," + std::to_string(r.iteration) + "," + r.actor_sha256;
    for (const SpreadMetric& m : spread_metrics()) s += "," + csv_number(m.of(r.learned));
    s += "\n";
  }
  return s;
}

std::string sweep_table(const SweepSummary& summary) {
  char line[512];
  std::string s;
  std::snprintf(line, sizeof(line), "%20s %9s %10s %10s %8s %10s %9s %9s  %s\n", "seed",
                "iteration", "error m", "p95 m", "<0.2 m", "collisions", "ttf med s", "return",
                "actor.bin sha256");
  s += line;
  for (const SeedOutcome& r : summary.runs) {
    const ControllerFigures& f = r.learned;
    std::snprintf(line, sizeof(line),
                  "%20llu %9lld %10.4f %10.4f %7.1f%% %9.1f%% %9.2f %9.2f  %.16s\n",
                  static_cast<unsigned long long>(r.seed), static_cast<long long>(r.iteration),
                  f.mean_final_error, f.p95_final_error, 100 * f.fraction_under_0_2,
                  100 * f.collision_fraction, f.time_to_formation_median, f.mean_return,
                  r.actor_sha256.c_str());
    s += line;
  }
  s += "over " + std::to_string(summary.runs.size()) + " seeds (mean ± sample std [min, max]):\n";
  for (const SpreadMetric& m : spread_metrics()) {
    const Spread sp = spread_of_metric(summary, m);
    if (sp.count == 0) {
      std::snprintf(line, sizeof(line), "  %-25s none (no seed's policy got there)\n", m.key);
    } else {
      const std::string of_seeds =
          sp.count == static_cast<int>(summary.runs.size())
              ? std::string()
              : " (the " + std::to_string(sp.count) + " seeds whose policy got there)";
      std::snprintf(line, sizeof(line), "  %-25s %.4g ± %.2g [%.4g, %.4g]%s\n", m.key, sp.mean,
                    sp.std, sp.min, sp.max, of_seeds.c_str());
    }
    s += line;
  }
  s += "on the same " + std::to_string(summary.eval_episodes) + " held-out starts (seed " +
       std::to_string(summary.eval_seed) + "):\n";
  s += "  " + figures_text(summary.analytic) + "\n";
  s += "  " + figures_text(summary.analytic_avoidance) + "\n";
  return s;
}

}  // namespace formation::trainer
