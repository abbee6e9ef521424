// The host side of the ray-batch pipeline: worker threads turn dataset objects into ready
// batches of B images x T rays (decoded, resized images; (u, v); occupancy rows; s) while the
// caller runs the device on the previous batch. SPEC 2: training takes a random view per
// image and 1024 random rays of that view's 5000; validation takes 2048.
//
// What batch i holds is a pure function of (objects, options.seed, i): worker count and timing
// never change it, and a resumed run that starts at batch i sees exactly what an unbroken run
// would.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <exception>
#include <map>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "core/data/color_jitter.hpp"
#include "core/data/dataset.hpp"

namespace rayonet::data {

struct SchedulerOptions {
  int batch_images = 64;     // B
  int rays_per_image = 1024; // T, at most the rays stored per view
  int image_size = 224;      // the encoder's input
  std::uint64_t seed = 0;
  // Train: an endless stream of epochs, each a fresh shuffle of the objects; a random view and
  // random rays (without replacement) per image. Otherwise one pass over the objects in
  // order, the last batch possibly smaller, each object with a view and rays fixed by the seed,
  // so every validation sees the same rays.
  bool train = true;
  // Train: each image jittered with factors drawn from its stream slot's own seed (so the
  // views and rays drawn are the same with and without it). Ignored otherwise.
  ColorJitter color_jitter;
  int workers = 2;           // threads building batches
  int queue_batches = 2;     // ready or in-progress batches ahead of the consumer (back-pressure)
  std::int64_t first_batch = 0;  // start of the stream (resume)
  // Train, data-parallel: each batch holds only images [shard_begin, shard_begin + shard_images)
  // of stream batch i (the same images, views and rays as in the whole batch); 0: all B.
  int shard_begin = 0, shard_images = 0;
};

struct HostBatch {
  std::int64_t index = 0;  // position in the stream
  std::int64_t epoch = 0;  // epoch of the batch's first image (train)
  int images = 0, rays = 0, samples = 0, image_size = 0;
  std::vector<float> image;      // [B, 3, S, S] planar RGB in [0, 1]
  std::vector<float> points;     // [B, T, 2] (u, v)
  std::vector<float> scales;     // [B] s = |t| of the view
  std::vector<float> occupancy;  // [B, T, M] 0 or 1
  std::vector<int> object, view; // [B]: index into the object list, view used
  std::vector<int> ray;          // [B, T]: which of the view's stored rays
};

// The images, views and rays of stream batch `index`, without loading anything (the plan the
// workers fill in). Exposed for tests and for tools that report what a run saw.
struct BatchPlan {
  std::int64_t epoch = 0;
  std::vector<int> object, view;
  std::vector<std::vector<int>> rays;  // per image
  std::vector<std::int64_t> slot;      // train: each image's position in the stream
};

class BatchScheduler {
 public:
  // `objects` and their views/ray counts are read once here (from each object's meta and
  // rays), so a dataset with a broken object fails now, naming the file, not mid-run.
  BatchScheduler(std::vector<DatasetObject> objects, SchedulerOptions options);
  ~BatchScheduler();  // stops and joins the workers; batches not taken are dropped
  BatchScheduler(const BatchScheduler&) = delete;
  BatchScheduler& operator=(const BatchScheduler&) = delete;

  // The next batch in stream order, blocking until it is ready. nullopt after the last batch
  // of a finite (non-train) pass. An error in a worker (a file gone corrupt since) is
  // rethrown here, for the batch it broke.
  std::optional<HostBatch> next();

  BatchPlan plan(std::int64_t index) const;
  // Batches of a finite pass; in train mode the number of batches per epoch, rounded up.
  std::int64_t batches_per_epoch() const;
  const std::vector<DatasetObject>& objects() const { return objects_; }
  // Seconds next() has spent waiting for workers, and the number of calls.
  double wait_seconds() const { return wait_seconds_; }

 private:
  void work();
  HostBatch build(std::int64_t index) const;
  std::int64_t end_batch() const;  // one past the last batch; max int64 in train mode

  std::vector<DatasetObject> objects_;
  SchedulerOptions options_;
  std::vector<int> views_, rays_;  // per object
  int samples_ = 0;

  std::mutex mutex_;
  std::condition_variable ready_, space_;
  std::map<std::int64_t, HostBatch> done_;
  std::map<std::int64_t, std::exception_ptr> failed_;
  std::int64_t next_to_build_ = 0, next_to_take_ = 0;
  bool stop_ = false;
  double wait_seconds_ = 0;
  std::vector<std::thread> workers_;
};

}  // namespace rayonet::data
