#include "core/data/scheduler.hpp"

#include <algorithm>
#include <chrono>
#include <limits>
#include <numeric>

#include "core/data/random.hpp"
#include "runtime/error.hpp"

namespace rayonet::data {

namespace {

// The first k of a seeded Fisher-Yates shuffle of 0 .. n - 1.
std::vector<int> first_of_shuffle(std::mt19937_64& rng, int n, int k) {
  std::vector<int> all(static_cast<std::size_t>(n));
  std::iota(all.begin(), all.end(), 0);
  for (int i = 0; i < k; ++i) std::swap(all[static_cast<std::size_t>(i)], all[i + uniform_index(rng, n - i)]);
  all.resize(static_cast<std::size_t>(k));
  return all;
}

}  // namespace

BatchScheduler::BatchScheduler(std::vector<DatasetObject> objects, SchedulerOptions options)
    : objects_(std::move(objects)), options_(options) {
  if (objects_.empty()) throw Error("scheduler: no objects");
  if (options_.batch_images < 1 || options_.rays_per_image < 1 || options_.image_size < 1 || options_.workers < 1 ||
      options_.queue_batches < 1 || options_.first_batch < 0)
    throw Error("scheduler: batch size, rays, image size, workers and queue length must be positive");
  options_.color_jitter.validate();
  if (options_.shard_images < 0 || options_.shard_begin < 0 ||
      (options_.shard_images > 0 && options_.shard_begin + options_.shard_images > options_.batch_images))
    throw Error("scheduler: the shard [" + std::to_string(options_.shard_begin) + ", " +
                std::to_string(options_.shard_begin + options_.shard_images) + ") is not inside a batch of " +
                std::to_string(options_.batch_images) + " images");
  for (const DatasetObject& o : objects_) {
    const ObjectRays r = load_object_rays(o);
    if (r.rays < options_.rays_per_image)
      throw Error("scheduler: object " + o.category + "/" + o.model + " has " + std::to_string(r.rays) +
                  " rays per view, fewer than the " + std::to_string(options_.rays_per_image) + " asked for per image");
    if (!views_.empty() && r.samples != samples_)
      throw Error("scheduler: object " + o.category + "/" + o.model + " has " + std::to_string(r.samples) +
                  " samples per ray, the others " + std::to_string(samples_));
    samples_ = r.samples;
    views_.push_back(r.views);
    rays_.push_back(r.rays);
  }
  next_to_build_ = next_to_take_ = options_.first_batch;
  for (int w = 0; w < options_.workers; ++w) workers_.emplace_back([this] { work(); });
}

BatchScheduler::~BatchScheduler() {
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  space_.notify_all();
  ready_.notify_all();
  for (std::thread& t : workers_) t.join();
}

std::int64_t BatchScheduler::batches_per_epoch() const {
  const auto n = static_cast<std::int64_t>(objects_.size());
  return (n + options_.batch_images - 1) / options_.batch_images;
}

std::int64_t BatchScheduler::end_batch() const {
  return options_.train ? std::numeric_limits<std::int64_t>::max() : batches_per_epoch();
}

BatchPlan BatchScheduler::plan(std::int64_t index) const {
  const auto n = static_cast<std::int64_t>(objects_.size());
  const std::int64_t B = options_.batch_images, T = options_.rays_per_image;
  BatchPlan p;
  if (options_.train) {
    // Image slot g of the stream is position g % n of epoch g / n's shuffle.
    std::int64_t cached_epoch = -1;
    std::vector<int> order;
    const bool shard = options_.shard_images > 0;
    const std::int64_t first = index * B + (shard ? options_.shard_begin : 0), count = shard ? options_.shard_images : B;
    p.epoch = index * B / n;
    for (std::int64_t g = first; g < first + count; ++g) {
      const std::int64_t epoch = g / n;
      if (epoch != cached_epoch) {
        std::mt19937_64 rng(derive_seed(options_.seed, "epoch/" + std::to_string(epoch)));
        order = first_of_shuffle(rng, static_cast<int>(n), static_cast<int>(n));
        cached_epoch = epoch;
      }
      const int object = order[static_cast<std::size_t>(g % n)];
      std::mt19937_64 rng(derive_seed(options_.seed, "image/" + std::to_string(g)));
      p.object.push_back(object);
      p.view.push_back(static_cast<int>(uniform_index(rng, static_cast<std::uint64_t>(views_[object]))));
      p.rays.push_back(first_of_shuffle(rng, rays_[object], static_cast<int>(T)));
      p.slot.push_back(g);
    }
  } else {
    for (std::int64_t i = index * B; i < std::min(n, (index + 1) * B); ++i) {
      const DatasetObject& o = objects_[static_cast<std::size_t>(i)];
      std::mt19937_64 rng(derive_seed(options_.seed, "fixed/" + o.category + "/" + o.model));
      const int object = static_cast<int>(i);
      p.object.push_back(object);
      p.view.push_back(static_cast<int>(uniform_index(rng, static_cast<std::uint64_t>(views_[object]))));
      p.rays.push_back(first_of_shuffle(rng, rays_[object], static_cast<int>(T)));
    }
  }
  return p;
}

HostBatch BatchScheduler::build(std::int64_t index) const {
  const BatchPlan p = plan(index);
  HostBatch b;
  b.index = index;
  b.epoch = p.epoch;
  b.images = static_cast<int>(p.object.size());
  b.rays = options_.rays_per_image;
  b.samples = samples_;
  b.image_size = options_.image_size;
  b.object = p.object;
  b.view = p.view;
  const std::size_t S = static_cast<std::size_t>(options_.image_size), T = static_cast<std::size_t>(b.rays),
                    M = static_cast<std::size_t>(b.samples);
  b.image.reserve(b.images * 3 * S * S);
  b.points.reserve(b.images * T * 2);
  b.occupancy.reserve(b.images * T * M);
  for (int i = 0; i < b.images; ++i) {
    const DatasetObject& o = objects_[static_cast<std::size_t>(p.object[i])];
    const int view = p.view[i];
    const ObjectRays r = load_object_rays(o);
    if (view >= r.views || r.rays != rays_[p.object[i]] || r.samples != b.samples)
      throw Error("scheduler: object " + o.category + "/" + o.model + " changed on disk during the run");
    std::vector<float> planar = to_planar_rgb(read_image(view_image_path(o, view), options_.image_size));
    if (options_.train && options_.color_jitter.enabled()) {
      std::mt19937_64 rng(derive_seed(options_.seed, "jitter/" + std::to_string(p.slot[static_cast<std::size_t>(i)])));
      apply_color_jitter(planar, draw_jitter_factors(options_.color_jitter, rng));
    }
    b.image.insert(b.image.end(), planar.begin(), planar.end());
    b.scales.push_back(r.scale(view));
    for (int ray : p.rays[static_cast<std::size_t>(i)]) {
      const std::size_t at = (static_cast<std::size_t>(view) * r.rays + ray) * 2;
      b.points.push_back(r.uv[at]);
      b.points.push_back(r.uv[at + 1]);
      b.ray.push_back(ray);
      for (int k = 0; k < b.samples; ++k) b.occupancy.push_back(static_cast<float>(r.occupied(view, ray, k)));
    }
  }
  return b;
}

void BatchScheduler::work() {
  for (;;) {
    std::int64_t index;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      space_.wait(lock, [&] {
        return stop_ || (next_to_build_ < end_batch() && next_to_build_ < next_to_take_ + options_.queue_batches);
      });
      if (stop_) return;
      index = next_to_build_++;
    }
    std::optional<HostBatch> batch;
    std::exception_ptr error;
    try {
      batch = build(index);
    } catch (...) {
      error = std::current_exception();
    }
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      if (error)
        failed_[index] = error;
      else
        done_[index] = std::move(*batch);
    }
    ready_.notify_all();
  }
}

std::optional<HostBatch> BatchScheduler::next() {
  std::unique_lock<std::mutex> lock(mutex_);
  if (next_to_take_ >= end_batch()) return std::nullopt;
  const std::int64_t index = next_to_take_;
  const auto t0 = std::chrono::steady_clock::now();
  ready_.wait(lock, [&] { return done_.count(index) || failed_.count(index); });
  wait_seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ++next_to_take_;
  space_.notify_all();
  if (auto f = failed_.find(index); f != failed_.end()) {
    const std::exception_ptr error = f->second;
    failed_.erase(f);
    std::rethrow_exception(error);
  }
  HostBatch batch = std::move(done_.at(index));
  done_.erase(index);
  return batch;
}

}  // namespace rayonet::data
