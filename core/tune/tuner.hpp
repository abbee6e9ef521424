// The kernel tuner behind `rayonet tune`: for each kernel family with profile parameters, it
// runs the family's workloads (the model's shapes) under every candidate parameter set,
// checks each candidate's outputs against the untouched profile's, times the candidates that
// agree, and keeps the fastest. The result is a profile to write as the device's tuning file
// (runtime/tuning_file.hpp).
#pragma once

#include <cstdio>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "runtime/context.hpp"

namespace rayonet::tune {

// One workload of a family on inputs it made on the context: run() enqueues its kernels with
// the context's current profile, output() reads back what candidates must agree on.
struct TuneCase {
  std::string name;
  std::function<void()> run;
  std::function<std::vector<float>()> output;
};

// Profile parameters to set on top of the profile being tuned.
struct Candidate {
  std::string name;
  std::vector<std::pair<std::string, int>> parameters;
};

struct Family {
  std::string name;
  // Besides these, the profile's own values run first, as the reference and the default.
  std::vector<Candidate> candidates;
  std::vector<TuneCase> cases;
};

struct TuneOptions {
  int repeats = 5;  // timed rounds; every round times each candidate once, interleaved
  // A candidate replaces the default only when its time is below (1 - min_gain) x the default's,
  // so noise alone does not move the profile.
  double min_gain = 0.03;
  // A candidate's outputs agree when every |value - reference| <= tolerance * max |reference|
  // of that case (the kernels are written to give the same bits; this allows a last place).
  double tolerance = 1e-5;
  // After its check, every case runs once more, timed; a candidate that takes more than
  // prune_factor x the default's time there, and prune_min_ms more, is left out of the rounds
  // (prune_factor 0: none is). One run is noisy: only clearly slow candidates, whose rounds
  // would cost the most, are pruned.
  double prune_factor = 2.0;
  double prune_min_ms = 20.0;
  std::FILE* progress = nullptr;  // a line per step when set
};

struct CandidateResult {
  Candidate candidate;
  bool accepted = false;
  std::string rejection;        // why not, when not accepted
  double first_ms = 0;          // the timed run after the check, summed over the cases
  std::vector<double> case_ms;  // median per case, when accepted
  double ms = 0;                // the sum of case_ms
};

struct FamilyResult {
  std::string family;
  std::vector<std::string> cases;           // the names of the cases, in case_ms's order
  std::vector<CandidateResult> candidates;  // [0] is the default
  std::size_t winner = 0;                   // index into candidates
};

struct TuneResult {
  DeviceProfile profile;  // the context's profile with every family's winner
  std::vector<FamilyResult> families;
};

// Tunes the families in order on ctx, starting from ctx.profile(); each family's winner stays
// set for the families after it, and ctx ends with the result's profile. Compiling a program
// and a new local size happen in an untimed first run of every case (the output check). A
// candidate the device rejects, whose program fails to build or whose launches fail, or whose
// outputs disagree, is reported and never chosen; so is one pruned as far slower than the
// default (TuneOptions::prune_factor). Throws Error when the default itself fails.
TuneResult tune(Context& ctx, const std::vector<Family>& families, const TuneOptions& options);

// The result as the tuning file's "results": per family, every candidate with its time or its
// rejection, and the winner.
nlohmann::json results_json(const TuneResult& result);

}  // namespace rayonet::tune
