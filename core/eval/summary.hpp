// Averaging evaluation results as SPEC.md section 4 asks: per category, then across
// categories (each category counts once, whatever its size).
#pragma once

#include <string>
#include <vector>

#include "core/eval/evaluate.hpp"

namespace rayonet {

struct ObjectRecord {
  data::DatasetObject object;
  bool failed = false;  // its data could not be read or evaluated; error says why
  std::string error;
  ObjectEvaluation evaluation;  // when not failed
  double seconds = 0;
};

struct CategorySummary {
  std::string category;
  int objects = 0;  // listed
  int failed = 0;   // not in the means
  int empty = 0;    // empty predictions: in the means, with the constants of metrics.hpp
  Metrics mean;     // over the objects that did not fail (all zero when none)

  int evaluated() const { return objects - failed; }
};

struct EvalSummary {
  std::vector<CategorySummary> categories;  // in the order they first appear
  // Counts summed over categories; mean = the mean of the category means over the
  // categories with at least one evaluated object.
  CategorySummary overall;
  int averaged_categories = 0;  // categories in overall.mean
};

EvalSummary summarize(const std::vector<ObjectRecord>& records);

}  // namespace rayonet
