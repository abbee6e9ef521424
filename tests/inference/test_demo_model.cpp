// The bundled demo model on held-out synthetic objects (its test set, of a seed never used in
// training: models/README.md): the example images are exactly those objects' view 00, and reconstructing
// them scores above the IoU floors stated below and in models/README.md. The objects are regenerated here
// from their seeds (synth and prepare are deterministic), so no dataset is committed.
#include <filesystem>
#include <iostream>

#include "core/data/dataset.hpp"
#include "core/data/prepare.hpp"
#include "core/data/random.hpp"
#include "core/data/synth.hpp"
#include "core/eval/evaluate.hpp"
#include "core/io/image.hpp"
#include "core/model/checkpoint.hpp"
#include "tests/testing.hpp"

namespace rayonet {

namespace fs = std::filesystem;

namespace {

// The test set of models/README.md: `rayonet synth --per-category 5 --seed 777` and `prepare
// --seed 777`, a seed never used in training.
constexpr std::uint64_t kDatasetSeed = 777;

std::string demo_model() { return std::string(RAYONET_SOURCE_DIR) + "/models/rayonet-demo.safetensors"; }

struct HeldOut {
  const char* category;
  const char* model;
  const char* example;  // examples/images/<example>.png
  double iou_floor;     // about 3/4 of what the shipped model scored here (models/README.md)
};

// The object folder prepare would write for category/model, with one view (view 00's camera
// and render depend only on the object's seed) and fewer evaluation points.
data::DatasetObject regenerate(const HeldOut& h, const fs::path& root) {
  const std::string name = std::string(h.category) + "/" + h.model;
  const data::SynthObject object = data::synth_object(h.category, data::derive_seed(kDatasetSeed, name));
  data::PrepareOptions o;
  o.views = 1;
  o.rays = 16;
  o.eval_points = 20000;
  o.seed = kDatasetSeed;
  const fs::path dir = root / h.category / h.model;
  data::prepare_object(object.mesh, dir.string(), o, data::derive_seed(kDatasetSeed, name), name, 2,
                       &object.appearance);
  return {h.category, h.model, dir.string()};
}

void PrintTo(const HeldOut& h, std::ostream* os) { *os << h.category << "/" << h.model; }

}  // namespace

class DemoModelTest : public ::testing::TestWithParam<HeldOut> {};

TEST_P(DemoModelTest, ReconstructsAHeldOutObjectAboveTheFloor) {
  const HeldOut h = GetParam();
  const fs::path root = fs::temp_directory_path() / ("rayonet-demo-" + std::to_string(::getpid()) + h.example);
  fs::remove_all(root);
  const data::DatasetObject object = regenerate(h, root);

  // The bundled example is that object's view 00, pixel for pixel.
  const Image bundled = read_image(std::string(RAYONET_SOURCE_DIR) + "/examples/images/" + h.example + ".png");
  const Image rendered = read_image(data::view_image_path(object, 0));
  EXPECT_EQ(bundled.rgb, rendered.rgb) << "examples/images/" << h.example << ".png is not " << h.category << "/"
                                       << h.model << " view 00";

  Context& ctx = testing::device();
  RayONet net(ctx, checkpoint_config(demo_model()));
  load_checkpoint(ctx, demo_model(), net.weights());
  InferenceNetwork inference(ctx, net);
  EvalOptions options;
  options.reconstruct.resolution = 64;
  options.reconstruct.grid_size = 128;
  options.metrics.surface_samples = 20000;
  const ObjectEvaluation e = evaluate_object(ctx, inference, object, options);
  std::cout << h.category << "/" << h.model << ": IoU " << e.metrics.iou << ", Chamfer-L1 " << e.metrics.chamfer_l1
            << ", NC " << e.metrics.normal_consistency << ", F-score " << e.metrics.fscore << "\n";
  ::testing::Test::RecordProperty("iou", std::to_string(e.metrics.iou));
  EXPECT_FALSE(e.metrics.empty);
  EXPECT_GT(e.metrics.iou, h.iou_floor);
  fs::remove_all(root);
}

INSTANTIATE_TEST_SUITE_P(HeldOut, DemoModelTest,
                         // Scored 0.349, 0.618 and 0.275 at S = 64 on PoCL (step-10750 model, 2026-12-17).
                         ::testing::Values(HeldOut{"chair", "0004", "chair", 0.26}, HeldOut{"car", "0000", "car", 0.46},
                                           HeldOut{"airplane", "0003", "airplane", 0.21}),
                         [](const auto& param_info) { return std::string(param_info.param.example); });

}  // namespace rayonet
