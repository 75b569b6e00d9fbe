// limo-mapper eval: the relations metric of a trajectory (app/relations_metric.h).

#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "app/commands.h"
#include "app/relations_metric.h"
#include "app/trajectory_file.h"

namespace app {
namespace {

struct EvalArgs {
  std::string relations;
  std::string trajectory;
  std::optional<int64_t> max_scan_gap;
  std::string composition = "kuemmerle";
  bool json = false;
};

std::string JsonNumber(double v) {
  if (!std::isfinite(v)) return "null";
  char buf[40];
  std::snprintf(buf, sizeof(buf), "%.10g", v);
  return buf;
}

std::string Fixed(double v, int decimals) {
  if (!std::isfinite(v)) return "n/a";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, v);
  return buf;
}

// The translation and rotation figures of one composition, as a JSON object.
std::string FiguresJson(const RelationsMetricResult& r) {
  return "{\"trans_abs_mean\": " + JsonNumber(r.trans_abs_m.mean) +
         ", \"trans_abs_std\": " + JsonNumber(r.trans_abs_m.std) +
         ", \"trans_sq_mean\": " + JsonNumber(r.trans_sq_m2.mean) +
         ", \"rot_abs_mean_deg\": " + JsonNumber(r.rot_abs_deg.mean) +
         ", \"rot_abs_std_deg\": " + JsonNumber(r.rot_abs_deg.std) +
         ", \"rot_sq_mean\": " + JsonNumber(r.rot_sq_deg2.mean) + "}";
}

const char* Formula(RelationsComposition c) {
  return c == RelationsComposition::kCartographer ? "(pose1^-1 * pose2) * true^-1"
                                                  : "true^-1 * (pose1^-1 * pose2)";
}

void PrintJson(const EvalArgs& args, const RelationsMetricResult& r,
               const RelationsMetricResult& other, std::FILE* out) {
  std::string s = "{";
  auto field = [&s](const char* key, const std::string& value) {
    if (s.size() > 1) s += ", ";
    s += '"';
    s += key;
    s += "\": ";
    s += value;
  };
  field("relations", std::to_string(r.used));
  field("trans_abs_mean", JsonNumber(r.trans_abs_m.mean));
  field("trans_abs_std", JsonNumber(r.trans_abs_m.std));
  field("trans_sq_mean", JsonNumber(r.trans_sq_m2.mean));
  field("trans_sq_std", JsonNumber(r.trans_sq_m2.std));
  field("rot_abs_mean_deg", JsonNumber(r.rot_abs_deg.mean));
  field("rot_abs_std_deg", JsonNumber(r.rot_abs_deg.std));
  field("rot_sq_mean", JsonNumber(r.rot_sq_deg2.mean));
  field("rot_sq_std", JsonNumber(r.rot_sq_deg2.std));
  field("interpolated", std::to_string(r.interpolated));
  field("dropped", std::to_string(r.dropped));
  if (args.max_scan_gap) {
    field("max_scan_gap", std::to_string(*args.max_scan_gap));
    field("beyond_max_scan_gap", std::to_string(r.beyond_max_scan_gap));
  }
  field("relations_in_file", std::to_string(r.relations_in_file));
  field("duplicate_times", std::to_string(r.duplicate_times));
  field("composition", "\"" + args.composition + "\"");
  // Both compositions, whichever --composition chose for the fields above.
  const bool kuemmerle = args.composition == "kuemmerle";
  field("kuemmerle", FiguresJson(kuemmerle ? r : other));
  field("cartographer", FiguresJson(kuemmerle ? other : r));
  s += "}\n";
  std::fputs(s.c_str(), out);
}

void PrintTable(const EvalArgs& args, const RelationsMetricResult& r,
                const RelationsMetricResult& other, RelationsComposition other_composition,
                std::FILE* out) {
  const char* formula = args.composition == "cartographer"
                            ? Formula(RelationsComposition::kCartographer)
                            : Formula(RelationsComposition::kKuemmerle);
  std::fprintf(out, "relations metric, error = %s (%s)\n", formula, args.composition.c_str());
  std::fprintf(out, "  relations used        %zu of %zu\n", r.used, r.relations_in_file);
  std::fprintf(out, "  interpolated          %zu\n", r.interpolated);
  std::fprintf(out, "  dropped (outside)     %zu\n", r.dropped);
  if (args.max_scan_gap) {
    std::fprintf(out, "  beyond max scan gap   %zu (max_scan_gap %lld)\n", r.beyond_max_scan_gap,
                 static_cast<long long>(*args.max_scan_gap));
  }
  if (r.duplicate_times > 0) {
    std::fprintf(out, "  duplicate times       %zu (first occurrence used)\n", r.duplicate_times);
  }
  std::fprintf(out, "  abs translation       %s +- %s m\n", Fixed(r.trans_abs_m.mean, 5).c_str(),
               Fixed(r.trans_abs_m.std, 5).c_str());
  std::fprintf(out, "  sq translation        %s +- %s m^2\n", Fixed(r.trans_sq_m2.mean, 5).c_str(),
               Fixed(r.trans_sq_m2.std, 5).c_str());
  std::fprintf(out, "  abs rotation          %s +- %s deg\n", Fixed(r.rot_abs_deg.mean, 5).c_str(),
               Fixed(r.rot_abs_deg.std, 5).c_str());
  std::fprintf(out, "  sq rotation           %s +- %s deg^2\n",
               Fixed(r.rot_sq_deg2.mean, 5).c_str(), Fixed(r.rot_sq_deg2.std, 5).c_str());
  std::fprintf(out, "and with error = %s (%s):\n", Formula(other_composition),
               std::string(ToString(other_composition)).c_str());
  std::fprintf(out, "  abs translation       %s +- %s m\n",
               Fixed(other.trans_abs_m.mean, 5).c_str(), Fixed(other.trans_abs_m.std, 5).c_str());
  std::fprintf(out, "  abs rotation          %s +- %s deg\n",
               Fixed(other.rot_abs_deg.mean, 5).c_str(), Fixed(other.rot_abs_deg.std, 5).c_str());
}

int RunEval(const EvalArgs& args, std::FILE* out, std::FILE* err) {
  const std::optional<RelationsComposition> composition =
      ParseRelationsComposition(args.composition);
  if (!composition) {
    std::fprintf(err, "eval: unknown --composition '%s' (cartographer or kuemmerle)\n",
                 args.composition.c_str());
    return kExitUsage;
  }
  std::string error;
  std::vector<Relation> relations;
  if (!ReadRelationsFile(args.relations, &relations, &error)) {
    std::fprintf(err, "eval: --relations %s\n", error.c_str());
    return kExitFailure;
  }
  if (relations.empty()) {
    std::fprintf(err, "eval: --relations %s: no relations in the file\n", args.relations.c_str());
    return kExitFailure;
  }
  std::vector<TrajectoryEntry> trajectory;
  if (!ReadTrajectoryFile(args.trajectory, &trajectory, &error)) {
    std::fprintf(err, "eval: --trajectory %s\n", error.c_str());
    return kExitFailure;
  }
  if (trajectory.empty()) {
    std::fprintf(err, "eval: --trajectory %s: no poses in the file\n", args.trajectory.c_str());
    return kExitFailure;
  }
  RelationsMetricOptions options;
  options.max_scan_gap = args.max_scan_gap;
  options.composition = *composition;
  const std::optional<RelationsMetricResult> result =
      ComputeRelationsMetric(relations, trajectory, options, &error);
  if (!result) {
    std::fprintf(err, "eval: %s vs %s: %s\n", args.trajectory.c_str(), args.relations.c_str(),
                 error.c_str());
    return kExitFailure;
  }
  // The other composition too: a target holds when it holds in both.
  RelationsMetricOptions other_options = options;
  other_options.composition = *composition == RelationsComposition::kKuemmerle
                                  ? RelationsComposition::kCartographer
                                  : RelationsComposition::kKuemmerle;
  const std::optional<RelationsMetricResult> other =
      ComputeRelationsMetric(relations, trajectory, other_options, &error);
  if (!other) {
    std::fprintf(err, "eval: %s vs %s: %s\n", args.trajectory.c_str(), args.relations.c_str(),
                 error.c_str());
    return kExitFailure;
  }
  if (args.json) {
    PrintJson(args, *result, *other, out);
  } else {
    PrintTable(args, *result, *other, other_options.composition, out);
  }
  return kExitOk;
}

}  // namespace

void AddEvalCommand(CLI::App& parent, int* exit_code) {
  auto args = std::make_shared<EvalArgs>();
  CLI::App* eval = parent.add_subcommand(
      "eval",
      "Score a trajectory (lines 'time x y theta', as replay writes them) against a relations "
      "file ('t1 t2 x y z roll pitch yaw', Kuemmerle et al. 2009): mean +- sample std of the "
      "translational and rotational errors, in both compositions (the fields of --composition, "
      "then the other's).");
  eval->add_option("--relations", args->relations, "relations file (ground truth)")->required();
  eval->add_option("--trajectory", args->trajectory, "trajectory file (time x y theta)")
      ->required();
  eval->add_option("--max-scan-gap", args->max_scan_gap,
                   "use only relations whose ends are at most N trajectory lines apart")
      ->check(CLI::Range(int64_t{0}, int64_t{1000000000}));
  eval->add_option("--composition", args->composition,
                   "error = E * true^-1 (cartographer, as compute_relations_metrics) or "
                   "true^-1 * E (kuemmerle)")
      ->check(CLI::IsMember({"cartographer", "kuemmerle"}))
      ->capture_default_str();
  eval->add_flag("--json", args->json, "print one JSON object instead of the table");
  eval->callback([args, exit_code] { *exit_code = RunEval(*args, stdout, stderr); });
}

}  // namespace app
