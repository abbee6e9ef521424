#include "core/eval/summary.hpp"

namespace rayonet {

namespace {

// Adds m into sum, field by field.
void accumulate(Metrics& sum, const Metrics& m) {
  for (const MetricField& f : metric_fields()) sum.*f.member += m.*f.member;
}

void divide(Metrics& sum, int n) {
  for (const MetricField& f : metric_fields()) sum.*f.member /= n;
}

}  // namespace

EvalSummary summarize(const std::vector<ObjectRecord>& records) {
  EvalSummary s;
  s.overall.category = "mean";
  for (const ObjectRecord& r : records) {
    auto it = s.categories.begin();
    while (it != s.categories.end() && it->category != r.object.category) ++it;
    if (it == s.categories.end()) {
      s.categories.emplace_back();
      s.categories.back().category = r.object.category;
      it = s.categories.end() - 1;
    }
    ++it->objects;
    if (r.failed) {
      ++it->failed;
      continue;
    }
    it->empty += r.evaluation.metrics.empty;
    accumulate(it->mean, r.evaluation.metrics);
  }
  for (CategorySummary& c : s.categories) {
    s.overall.objects += c.objects;
    s.overall.failed += c.failed;
    s.overall.empty += c.empty;
    if (c.evaluated() == 0) continue;
    divide(c.mean, c.evaluated());
    accumulate(s.overall.mean, c.mean);
    ++s.averaged_categories;
  }
  if (s.averaged_categories) divide(s.overall.mean, s.averaged_categories);
  return s;
}

}  // namespace rayonet
