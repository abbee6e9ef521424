// The dataset loader and the ray-batch scheduler on a real prepared dataset: every ray it
// delivers is the stored one with its occupancy, each object once per epoch, the same batches
// for any worker count and after a restart, errors that name the file.
#include <filesystem>
#include <fstream>
#include <map>
#include <numeric>
#include <set>

#include "core/data/dataset.hpp"
#include "core/data/scheduler.hpp"
#include "core/io/image.hpp"
#include "runtime/error.hpp"
#include "tests/data/dataset_fixture.hpp"

namespace rayonet::data {

namespace fs = std::filesystem;

namespace {

// Checks every ray of the batch against the object's files: (u, v), occupancy, s, and the image.
void expect_batch_matches_files(const HostBatch& b, const std::vector<DatasetObject>& objects, int image_size) {
  const std::size_t T = static_cast<std::size_t>(b.rays), M = static_cast<std::size_t>(b.samples);
  const std::size_t plane = 3 * static_cast<std::size_t>(image_size) * image_size;
  for (int i = 0; i < b.images; ++i) {
    const DatasetObject& o = objects[static_cast<std::size_t>(b.object[i])];
    const ObjectRays r = load_object_rays(o);
    const int view = b.view[i];
    ASSERT_GE(view, 0);
    ASSERT_LT(view, r.views);
    EXPECT_EQ(b.scales[i], r.scale(view));
    const std::vector<float> planar = to_planar_rgb(read_image(view_image_path(o, view), image_size));
    EXPECT_TRUE(std::equal(planar.begin(), planar.end(), b.image.begin() + static_cast<std::ptrdiff_t>(i * plane)));
    for (std::size_t t = 0; t < T; ++t) {
      const std::size_t slot = i * T + t;
      const int ray = b.ray[slot];
      ASSERT_GE(ray, 0);
      ASSERT_LT(ray, r.rays);
      const std::size_t at = (static_cast<std::size_t>(view) * r.rays + ray) * 2;
      EXPECT_EQ(b.points[2 * slot], r.uv[at]);
      EXPECT_EQ(b.points[2 * slot + 1], r.uv[at + 1]);
      for (std::size_t k = 0; k < M; ++k)
        ASSERT_EQ(b.occupancy[slot * M + k], static_cast<float>(r.occupied(view, ray, static_cast<int>(k))))
            << o.model << " view " << view << " ray " << ray << " sample " << k;
    }
  }
}

}  // namespace

TEST(Dataset, ListsSplitsAndLoadsWhatPrepareWrote) {
  testing::TinyDataset ds(2, 5, 3, 300);
  const auto train = list_split(ds.dir(), "train"), val = list_split(ds.dir(), "val"), test = list_split(ds.dir(), "test");
  EXPECT_EQ(train.size() + val.size() + test.size(), 10u);
  const ObjectRays r = load_object_rays(train[0]);
  EXPECT_EQ(r.views, 3);
  EXPECT_EQ(r.rays, 300);
  EXPECT_EQ(r.samples, 128);
  EXPECT_EQ(r.uv.size(), 3u * 300 * 2);
  EXPECT_EQ(r.occupancy.size(), 3u * 300 * 16);
  // Every view's s lies in the prepare distance range.
  for (int v = 0; v < r.views; ++v) {
    EXPECT_GE(r.scale(v), 0.65 * 1.9 - 1e-4);
    EXPECT_LE(r.scale(v), 0.85 * 1.9 + 1e-4);
  }
  // Some rays hit the object, most samples are empty.
  std::int64_t occupied = 0;
  for (int ray = 0; ray < r.rays; ++ray)
    for (int k = 0; k < r.samples; ++k) occupied += r.occupied(0, ray, k);
  EXPECT_GT(occupied, 0);
  EXPECT_LT(occupied, r.rays * r.samples / 2);
}

TEST(Dataset, CorruptOrMissingFilesAreNamed) {
  testing::TinyDataset ds(1, 4, 2, 100);
  const auto objects = list_split(ds.dir(), "train");
  const DatasetObject& o = objects[0];
  const auto expect_error_naming = [&](const std::string& name) {
    try {
      load_object_rays(o);
      ADD_FAILURE() << "no error for a broken " << name;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  };
  const fs::path rays = fs::path(o.dir) / "rays.safetensors";
  const auto size = fs::file_size(rays);
  fs::resize_file(rays, size / 2);
  expect_error_naming("rays.safetensors");

  { std::ofstream(fs::path(o.dir) / "meta.json") << "{\"views\": 2"; }
  expect_error_naming("meta.json");
  { std::ofstream(fs::path(o.dir) / "meta.json") << "{\"format_version\": 99, \"views\": 2}"; }
  expect_error_naming("meta.json");

  fs::remove(fs::path(o.dir) / "cameras.safetensors");
  { std::ofstream(fs::path(o.dir) / "meta.json") << "{\"format_version\": 1, \"views\": 2, \"rays_per_view\": 100, \"samples_per_ray\": 128}"; }
  expect_error_naming("cameras.safetensors");

  fs::remove(fs::path(o.dir) / "done");
  try {
    list_split(ds.dir(), "train");
    ADD_FAILURE() << "no error for an unfinished object";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(o.model), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("done"), std::string::npos) << e.what();
  }
}

// meta.json's counts are checked against a cap before anything is computed from them: 2^31 - 1
// samples per ray overflowed the packed row size, 2^40 points wrapped into an int.
TEST(Dataset, MetaCountsAreCappedBeforeUse) {
  const fs::path dir = fs::temp_directory_path() / ("rayonet-meta-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const DatasetObject o{"category", "model", dir.string()};
  const auto expect_refused = [&](const std::string& counts, const std::string& why) {
    { std::ofstream(dir / "meta.json") << "{\"format_version\": 1, " << counts << "}"; }
    for (const bool rays : {true, false}) {
      try {
        if (rays) load_object_rays(o);
        else load_eval_ground_truth(o);
        ADD_FAILURE() << "no error for " << counts;
      } catch (const Error& e) {
        const std::string message = e.what();
        EXPECT_NE(message.find((dir / "meta.json").string()), std::string::npos) << message;
        EXPECT_NE(message.find(why), std::string::npos) << message;
      }
    }
  };
  expect_refused(R"("views": 2147483647, "rays_per_view": 2147483647, "samples_per_ray": 2147483647,)"
                 R"( "eval_points": 2147483647, "surface_points": 1)",
                 "is 2147483647, not in [1, 16777216]");
  expect_refused(R"("views": 1099511627776, "rays_per_view": 3, "samples_per_ray": 8,)"
                 R"( "eval_points": 1099511627776, "surface_points": 1)",
                 "must be an integer in [-2147483648, 2147483647], got 1099511627776");
  fs::remove_all(dir);
}

TEST(Scheduler, EveryObjectOncePerEpochWithTheStoredRays) {
  testing::TinyDataset ds(2, 5, 3, 300);
  const auto objects = list_split(ds.dir(), "train");
  const int n = static_cast<int>(objects.size());
  SchedulerOptions o;
  o.batch_images = 3;  // does not divide the object count: batches straddle epochs
  o.rays_per_image = 40;
  o.image_size = 32;
  o.seed = 9;
  BatchScheduler scheduler(objects, o);
  std::map<std::int64_t, std::multiset<int>> seen;  // epoch -> objects
  const int batches = (3 * n + 2) / 3;                 // three epochs' worth of image slots
  for (int b = 0; b < batches; ++b) {
    const HostBatch batch = *scheduler.next();
    EXPECT_EQ(batch.index, b);
    ASSERT_EQ(batch.images, 3);
    expect_batch_matches_files(batch, objects, o.image_size);
    for (int i = 0; i < batch.images; ++i) {
      const std::int64_t slot = static_cast<std::int64_t>(b) * 3 + i;
      seen[slot / n].insert(batch.object[i]);
      const std::set<int> rays(batch.ray.begin() + i * 40, batch.ray.begin() + (i + 1) * 40);
      EXPECT_EQ(rays.size(), 40u) << "rays repeat within an image";
    }
  }
  for (std::int64_t epoch = 0; epoch < 3; ++epoch) {
    ASSERT_EQ(seen[epoch].size(), static_cast<std::size_t>(n)) << "epoch " << epoch;
    for (int obj = 0; obj < n; ++obj) EXPECT_EQ(seen[epoch].count(obj), 1u) << "object " << obj << " epoch " << epoch;
  }
}

TEST(Scheduler, OnePassDeliversEveryRayOfTheChosenViewExactlyOnce) {
  testing::TinyDataset ds(2, 5, 3, 200);
  const auto objects = list_split(ds.dir(), "train");
  SchedulerOptions o;
  o.batch_images = 3;
  o.rays_per_image = 200;  // all of them
  o.image_size = 32;
  o.train = false;
  BatchScheduler scheduler(objects, o);
  EXPECT_EQ(scheduler.batches_per_epoch(), static_cast<std::int64_t>((objects.size() + 2) / 3));
  std::vector<int> objects_seen;
  while (std::optional<HostBatch> b = scheduler.next()) {
    expect_batch_matches_files(*b, objects, o.image_size);
    for (int i = 0; i < b->images; ++i) {
      objects_seen.push_back(b->object[i]);
      std::vector<int> rays(b->ray.begin() + i * 200, b->ray.begin() + (i + 1) * 200);
      std::sort(rays.begin(), rays.end());
      for (int r = 0; r < 200; ++r) ASSERT_EQ(rays[static_cast<std::size_t>(r)], r);
    }
  }
  std::vector<int> want(objects.size());
  std::iota(want.begin(), want.end(), 0);
  EXPECT_EQ(objects_seen, want);
  EXPECT_FALSE(scheduler.next().has_value());
}

TEST(Scheduler, BatchesDependOnlyOnSeedAndIndex) {
  testing::TinyDataset ds(2, 4, 3, 100);
  const auto objects = list_split(ds.dir(), "train");
  SchedulerOptions o;
  o.batch_images = 2;
  o.rays_per_image = 30;
  o.image_size = 32;
  o.seed = 1;
  std::vector<HostBatch> one_worker;
  {
    o.workers = 1;
    BatchScheduler s(objects, o);
    for (int b = 0; b < 7; ++b) one_worker.push_back(*s.next());
  }
  o.workers = 3;
  o.queue_batches = 4;
  o.first_batch = 3;  // a resumed run
  BatchScheduler resumed(objects, o);
  for (int b = 3; b < 7; ++b) {
    const HostBatch got = *resumed.next();
    const HostBatch& want = one_worker[static_cast<std::size_t>(b)];
    EXPECT_EQ(got.index, b);
    EXPECT_EQ(got.object, want.object);
    EXPECT_EQ(got.view, want.view);
    EXPECT_EQ(got.ray, want.ray);
    EXPECT_EQ(got.points, want.points);
    EXPECT_EQ(got.occupancy, want.occupancy);
    EXPECT_EQ(got.image, want.image);
  }
  o.seed = 2;
  o.first_batch = 0;
  BatchScheduler other(objects, o);
  EXPECT_NE(other.next()->ray, one_worker[0].ray);
}

TEST(Scheduler, AWorkerErrorReachesTheCallerNamingTheFile) {
  testing::TinyDataset ds(1, 4, 2, 100);
  const auto objects = list_split(ds.dir(), "train");
  SchedulerOptions o;
  o.batch_images = static_cast<int>(objects.size());
  o.rays_per_image = 10;
  o.image_size = 32;
  o.workers = 1;
  o.queue_batches = 1;
  BatchScheduler scheduler(objects, o);
  ASSERT_TRUE(scheduler.next().has_value());  // batch 0 was built before the damage
  // Damage every view image: the next batch cannot be built.
  for (const DatasetObject& obj : objects)
    for (int v = 0; v < 2; ++v) std::ofstream(view_image_path(obj, v)) << "not a png";
  try {
    // Batch 1 may have been built before the damage; batch 2 cannot have been (queue of 1).
    for (int b = 1; b <= 2; ++b) (void)scheduler.next();
    ADD_FAILURE() << "no error for a corrupt image";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(".png"), std::string::npos) << e.what();
  }
}

TEST(Scheduler, TooFewStoredRaysIsAnErrorAtConstruction) {
  testing::TinyDataset ds(1, 2, 2, 50);
  const auto objects = list_split(ds.dir(), "train");
  SchedulerOptions o;
  o.rays_per_image = 51;
  try {
    BatchScheduler s(objects, o);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("50 rays per view"), std::string::npos) << e.what();
  }
}

TEST(Scheduler, DestroyingItWithWorkersWaitingDoesNotHang) {
  testing::TinyDataset ds(1, 3, 2, 50);
  const auto objects = list_split(ds.dir(), "train");
  SchedulerOptions o;
  o.batch_images = 1;
  o.rays_per_image = 10;
  o.image_size = 32;
  o.workers = 3;
  o.queue_batches = 2;
  for (int i = 0; i < 5; ++i) {
    BatchScheduler s(objects, o);
    if (i % 2) (void)s.next();
  }
  SUCCEED();
}

}  // namespace rayonet::data
