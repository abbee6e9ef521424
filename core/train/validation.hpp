// Validation of a training run's current weights on its val split (Eval-mode batch norm):
// mean per-image ray IoU at train.threshold and mean loss.
#pragma once

#include "core/train/trainer.hpp"
#include "core/train/training_state.hpp"

namespace rayonet {

// Data parallel: rank r validates objects [r * n / N, (r + 1) * n / N) (each object's view
// and rays depend on the object alone), and the sums are added up over the ranks.
TrainingRun::Validation validate_run(TrainingState& s);

}  // namespace rayonet
