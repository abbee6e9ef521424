#include "core/tune/tuner.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "runtime/error.hpp"

namespace rayonet::tune {

namespace {

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::string parameters_text(const std::vector<std::pair<std::string, int>>& parameters) {
  std::string out;
  for (const auto& [name, value] : parameters) out += (out.empty() ? "" : " ") + name + "=" + std::to_string(value);
  return out;
}

// Why `actual` disagrees with `reference`, or empty when it agrees.
std::string disagreement(const std::vector<float>& actual, const std::vector<float>& reference, double tolerance) {
  if (actual.size() != reference.size())
    return std::to_string(actual.size()) + " outputs instead of " + std::to_string(reference.size());
  double scale = 0;
  for (float r : reference) scale = std::max(scale, std::fabs(static_cast<double>(r)));
  const double allowed = tolerance * scale;
  double worst = 0;
  std::size_t worst_at = 0;
  for (std::size_t i = 0; i < actual.size(); ++i) {
    const double d = std::fabs(static_cast<double>(actual[i]) - reference[i]);
    if (std::isnan(d) || d > worst) {
      worst = std::isnan(d) ? INFINITY : d;
      worst_at = i;
    }
  }
  if (worst <= allowed) return "";
  return "output " + std::to_string(worst_at) + " is " + std::to_string(actual[worst_at]) + ", the default's " +
         std::to_string(reference[worst_at]) + " (allowed difference " + std::to_string(allowed) + ")";
}

DeviceProfile with(const DeviceProfile& base, const Candidate& c) {
  DeviceProfile p = base;
  for (const auto& [name, value] : c.parameters) p.set(name, value);
  return p;
}

void say(const TuneOptions& options, const std::string& line) {
  if (options.progress) {
    std::fprintf(options.progress, "%s\n", line.c_str());
    std::fflush(options.progress);
  }
}

// Milliseconds of one run of the case, the queue drained before and after.
double time_case(Context& ctx, const TuneCase& c) {
  using clock = std::chrono::steady_clock;
  ctx.finish();
  const auto t0 = clock::now();
  c.run();
  ctx.finish();
  return std::chrono::duration<double, std::milli>(clock::now() - t0).count();
}

// The family's result before any run: the default (working) first, then each candidate that
// changes it; profiles gets one entry per candidate, set when it is first run.
FamilyResult family_candidates(const Family& family, const DeviceProfile& working,
                               std::vector<DeviceProfile>& profiles) {
  FamilyResult fr;
  fr.family = family.name;
  for (const TuneCase& c : family.cases) fr.cases.push_back(c.name);
  const auto result_of = [](const Candidate& c) {
    CandidateResult r;
    r.candidate = c;
    return r;
  };
  fr.candidates.push_back(result_of(Candidate{"default", {}}));
  profiles.push_back(working);
  for (const Candidate& c : family.candidates) {
    try {
      if (with(working, c).parameters() == working.parameters()) continue;  // the default again
    } catch (const Error&) {  // an unknown parameter: rejected below
    }
    fr.candidates.push_back(result_of(c));
    profiles.push_back(working);
  }
  return fr;
}

// An untimed first run of each case compiles and is checked against the default's outputs;
// a second, timed, prunes candidates far slower than the default. What passes is accepted.
void check_candidates(Context& ctx, const Family& family, const DeviceProfile& working, const TuneOptions& options,
                      FamilyResult& fr, std::vector<DeviceProfile>& profiles) {
  std::vector<std::vector<float>> reference(family.cases.size());
  for (std::size_t i = 0; i < fr.candidates.size(); ++i) {
    CandidateResult& cr = fr.candidates[i];
    const std::string label = family.name + " " + std::to_string(i + 1) + "/" + std::to_string(fr.candidates.size()) +
                              " " + cr.candidate.name;
    try {
      profiles[i] = with(working, cr.candidate);
      ctx.set_profile(profiles[i]);
      for (std::size_t k = 0; k < family.cases.size(); ++k) {
        family.cases[k].run();
        std::vector<float> out = family.cases[k].output();
        if (i == 0) {
          reference[k] = std::move(out);
          continue;
        }
        const std::string why = disagreement(out, reference[k], options.tolerance);
        if (!why.empty()) throw Error(family.cases[k].name + ": " + why);
      }
      cr.first_ms = 0;
      for (const TuneCase& c : family.cases) cr.first_ms += time_case(ctx, c);
      const double limit = options.prune_factor * fr.candidates[0].first_ms;
      if (i > 0 && options.prune_factor > 0 && cr.first_ms > limit &&
          cr.first_ms - fr.candidates[0].first_ms > options.prune_min_ms) {
        cr.rejection = "pruned: " + std::to_string(cr.first_ms) + " ms in its first timed run, over " +
                       std::to_string(options.prune_factor) + " x the default's " +
                       std::to_string(fr.candidates[0].first_ms) + " ms";
        say(options, "tune " + label + ": " + cr.rejection);
        continue;
      }
      cr.accepted = true;
      say(options, "tune " + label + ": built and checked, " + std::to_string(cr.first_ms) + " ms");
    } catch (const Error& e) {
      if (i == 0) {
        ctx.set_profile(working);
        throw Error("tune " + family.name + ": the default profile fails: " + e.what());
      }
      cr.accepted = false;
      cr.rejection = std::string("rejected: ") + e.what();
      say(options, "tune " + label + ": " + cr.rejection);
    }
  }
}

// Timed rounds, candidates interleaved within each round so load changes hit them alike; each
// accepted candidate gets the median per case and their sum.
void time_candidates(Context& ctx, const Family& family, const TuneOptions& options,
                     const std::vector<DeviceProfile>& profiles, FamilyResult& fr) {
  std::vector<std::vector<std::vector<double>>> times(fr.candidates.size(),
                                                      std::vector<std::vector<double>>(family.cases.size()));
  for (int round = 0; round < options.repeats; ++round) {
    for (std::size_t i = 0; i < fr.candidates.size(); ++i) {
      if (!fr.candidates[i].accepted) continue;
      ctx.set_profile(profiles[i]);
      for (std::size_t k = 0; k < family.cases.size(); ++k) times[i][k].push_back(time_case(ctx, family.cases[k]));
    }
    say(options, "tune " + family.name + ": round " + std::to_string(round + 1) + "/" + std::to_string(options.repeats));
  }
  for (std::size_t i = 0; i < fr.candidates.size(); ++i) {
    CandidateResult& cr = fr.candidates[i];
    if (!cr.accepted || options.repeats < 1) continue;
    for (const auto& t : times[i]) cr.case_ms.push_back(median(t));
    cr.ms = 0;
    for (double t : cr.case_ms) cr.ms += t;
  }
}

// The fastest accepted candidate, or the default unless that is min_gain faster.
std::size_t choose_winner(const FamilyResult& fr, const TuneOptions& options) {
  std::size_t best = 0;
  for (std::size_t i = 1; i < fr.candidates.size(); ++i)
    if (fr.candidates[i].accepted && fr.candidates[i].ms < fr.candidates[best].ms) best = i;
  if (best != 0 && fr.candidates[best].ms >= (1.0 - options.min_gain) * fr.candidates[0].ms) best = 0;
  return best;
}

}  // namespace

TuneResult tune(Context& ctx, const std::vector<Family>& families, const TuneOptions& options) {
  TuneResult result;
  DeviceProfile working = ctx.profile();
  for (const Family& family : families) {
    std::vector<DeviceProfile> profiles;
    FamilyResult fr = family_candidates(family, working, profiles);
    check_candidates(ctx, family, working, options, fr, profiles);
    time_candidates(ctx, family, options, profiles, fr);
    fr.winner = choose_winner(fr, options);
    working = profiles[fr.winner];
    ctx.set_profile(working);
    say(options, "tune " + family.name + ": " + fr.candidates[fr.winner].candidate.name +
                     (fr.winner == 0 ? "" : " (" + parameters_text(fr.candidates[fr.winner].candidate.parameters) + ")"));
    result.families.push_back(std::move(fr));
  }
  working.origin = "rayonet tune";
  result.profile = working;
  ctx.set_profile(working);
  return result;
}

nlohmann::json results_json(const TuneResult& result) {
  nlohmann::json out = nlohmann::json::object();
  for (const FamilyResult& fr : result.families) {
    nlohmann::json candidates = nlohmann::json::array();
    for (const CandidateResult& cr : fr.candidates) {
      nlohmann::json c = {{"name", cr.candidate.name}, {"parameters", nlohmann::json::object()}};
      for (const auto& [name, value] : cr.candidate.parameters) c["parameters"][name] = value;
      if (cr.accepted) {
        c["ms"] = cr.ms;
        c["case_ms"] = cr.case_ms;
      } else {
        c["rejected"] = cr.rejection;
      }
      candidates.push_back(c);
    }
    out[fr.family] = {{"cases", fr.cases},
                      {"winner", fr.candidates[fr.winner].candidate.name},
                      {"default_ms", fr.candidates[0].ms},
                      {"winner_ms", fr.candidates[fr.winner].ms},
                      {"candidates", candidates}};
  }
  return out;
}

}  // namespace rayonet::tune
