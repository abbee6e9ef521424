// rayonet's public API: single-image 3D reconstruction with a Ray-ONet checkpoint on any
// OpenCL device, and training one on a prepared dataset. An outside project needs only this header (and the two it includes):
//
//   find_package(rayonet REQUIRED)
//   target_link_libraries(app PRIVATE rayonet::rayonet)
//
//   rayonet::Reconstructor reconstructor("model.safetensors");
//   reconstructor.reconstruct("chair.png").write_mesh("chair.obj");
//
//   rayonet::Trainer trainer("data", "run", "configs/demo.json");
//   trainer.train();  // then run/best.safetensors is a model for Reconstructor
//
// The device, OpenCL and the network stay behind Reconstructor's and Trainer's pointers. Every failure
// (unreadable model or image, no matching device, bad options) throws an exception derived
// from std::runtime_error whose message names the cause.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "rayonet/reconstruct_options.hpp"
#include "rayonet/version.hpp"

namespace rayonet {

// A triangle mesh; faces index vertices counter-clockwise seen from outside.
struct Mesh {
  std::vector<std::array<float, 3>> vertices;
  std::vector<std::array<int, 3>> faces;

  bool empty() const { return faces.empty(); }
};

// What one image gives.
struct ReconstructionResult {
  int resolution = 0;  // S: the network was queried on S x S rays, u, v = linspace(0, 1, S)
  int samples = 0;     // M: samples per ray, at camera z-depths linspace(depth_min, depth_max, M)
  float depth_min = 0, depth_max = 0;
  std::vector<float> probabilities;  // occupancy probabilities [S * S rays (v * S + u), M]
  Mesh mesh;  // camera frame of the input image (x right, y down, z forward); empty when
              // no probability reaches the threshold
  double network_ms = 0, meshing_ms = 0;

  // Writes the mesh as .obj, .ply, .off or .glb (by the extension), atomically. A .glb
  // (glTF 2.0 binary) is turned into glTF's frame: y up, +z toward the viewer.
  void write_mesh(const std::string& path) const;
};

// The bundled model (rayonet-demo.safetensors), which a Reconstructor or `rayonet reconstruct`
// uses when no model is named: $RAYONET_MODEL when set, else the first folder holding it of
// first_dirs, the running binary's folder and its ../share/rayonet/models, the install prefix's
// share/rayonet/models and the source tree's models/. Throws, listing every place looked at,
// when none holds it.
std::string default_model_path(const std::vector<std::string>& first_dirs = {});

// An OpenCL device as `rayonet devices` lists it.
struct Device {
  int index = 0;  // what a device selector's number refers to
  std::string name, platform, vendor;
  std::string type;  // "gpu", "cpu" or "other"
  std::string driver_version, opencl_c_version;
  std::uint32_t compute_units = 0;
  std::uint64_t global_mem_bytes = 0;
  bool selected = false;  // the one an empty selector takes ($RAYONET_DEVICE, else first GPU, else CPU)
};
// Every device of every platform. Throws when there is no OpenCL platform, or when
// $RAYONET_DEVICE matches no device.
std::vector<Device> devices();

// Compiling on every core. A first run compiles its OpenCL programs up front, one per core at
// a time; PoCL compiles one program at a time per process, so that takes worker processes.
// `command` (a program, then its arguments) starts one: the device index and the cache folder
// are appended, and the process must exit with serve_build_requests(index, folder). Empty, the
// default, compiles on threads instead. The rayonet tool names itself (`rayonet
// build-worker`), the Python package its interpreter. Set it before the first Reconstructor
// or Trainer.
void set_build_worker_command(std::vector<std::string> command);
const std::vector<std::string>& build_worker_command();
int serve_build_requests(int device_index, const std::string& cache_dir);

// Called after each ray batch with the rays done so far and the rays in all.
using ProgressCallback = std::function<void(std::int64_t done, std::int64_t total)>;

// A checkpoint loaded onto one device. One thread at a time may use a Reconstructor; a
// moved-from one may only be destroyed or assigned to.
class Reconstructor {
 public:
  // model_path: a rayonet checkpoint (.safetensors; its config is read from the file).
  // device: an index from `rayonet devices`, "cpu", "gpu", or part of the device or platform
  // name (case-insensitive); empty takes $RAYONET_DEVICE, else the first GPU, else the first CPU.
  explicit Reconstructor(const std::string& model_path, const std::string& device = "");
  ~Reconstructor();
  Reconstructor(Reconstructor&&) noexcept;
  Reconstructor& operator=(Reconstructor&&) noexcept;
  Reconstructor(const Reconstructor&) = delete;
  Reconstructor& operator=(const Reconstructor&) = delete;

  std::string device_name() const;
  int image_size() const;  // the network's square input; images are padded to a square, then resized

  // Any image OpenCV reads, at any size (non-square: padded to a square in the border's
  // median colour); alpha is the object's mask (composited onto white); a JPEG is turned
  // upright by its EXIF orientation.
  ReconstructionResult reconstruct(const std::string& image_path, const ReconstructOptions& options = {},
                                   const ProgressCallback& progress = {});
  // planar_rgb: [3, height, width] row-major, values in [0, 1], at any size.
  ReconstructionResult reconstruct(const std::vector<float>& planar_rgb, int width, int height,
                                   const ReconstructOptions& options = {}, const ProgressCallback& progress = {});

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// After every training step (on every rank of a data-parallel run).
struct TrainProgress {
  std::int64_t step = 0, steps = 0;
  double loss = 0, grad_norm = 0;  // averaged over the ranks
  double images_per_s = 0, rays_per_s = 0;  // over the steps since the last log line
  double data_wait_share = 0;               // share of step time spent waiting for batches
  double eta_s = 0;
  bool validated = false;       // this step ran a validation
  double val_loss = 0, val_iou = 0;  // its mean loss and mean ray IoU (when validated)
  double best_val_iou = -1;     // the best so far (-1 before the first validation)
};
using TrainCallback = std::function<void(const TrainProgress&)>;

// How a Trainer trains: what `rayonet train`'s flags set.
struct TrainerOptions {
  std::string config_path;             // JSON {"model": {...}, "train": {...}}; empty: the SPEC defaults
  std::vector<std::string> overrides;  // "section.key=value" applied on top (e.g. "train.steps=500")
  // Continue the run in run_dir from its last.safetensors with its own config.json (then
  // config_path must be empty; overrides still apply).
  bool resume = false;
  // As Reconstructor's. Data parallel: a comma-separated list gives each rank its local
  // rank's entry, and empty (without $RAYONET_DEVICE) each rank its local GPU, round robin.
  std::string device;
  std::string init_encoder;  // a ResNet-18 converted by `rayonet import --encoder-init` (new runs only)
  // Data parallel, when rayonet is built with MPI and launched by `mpirun -np N`: batch-norm
  // statistics over the global batch (the same as one process) or over each rank's share;
  // a collective that waits mpi_timeout_s (a rank died or hangs) ends the job, 0: never.
  bool sync_batchnorm = true;
  double mpi_timeout_s = 300;
};

// What a Trainer was set up with.
struct TrainerInfo {
  int rank = 0, ranks = 1;  // this process among those of a data-parallel run
  std::string device_name;
  std::int64_t first_step = 0, steps = 0;  // first_step: done before (resume)
  int batch_images = 0, rays_per_image = 0;  // batch_images: the global batch, over all ranks
  double lr = 0;
  std::vector<std::string> incomplete_objects;  // "category/model" listed without their done marker, left out
};

// Seconds summed over the steps of a train() call, by phase.
struct TrainTimes {
  double data_wait = 0, upload = 0, forward = 0, loss = 0, backward = 0, check = 0, optimizer = 0;
  double allreduce = 0, batchnorm_sync = 0;  // data parallel: gradients; batch norm (inside forward and backward)
  double encoder_forward = 0, decoder_forward = 0, decoder_backward = 0, encoder_backward = 0;
  std::int64_t steps = 0;
};

struct TrainResult {
  std::int64_t last_step = 0;
  bool stopped = false;  // by the stop flag, before the configured steps
  double best_val_iou = -1;
  std::int64_t best_step = 0;
  TrainTimes times;
};

// Training on a prepared dataset (`rayonet prepare`) into a run folder: what `rayonet train`
// runs (checkpoints, log, curves; see the README's Training section). Launched by `mpirun -np
// N`, each rank's Trainer trains its share of every batch (data parallel); an error on one
// rank then ends the whole job, since the others would wait for it.
class Trainer {
 public:
  Trainer(const std::string& data_dir, const std::string& run_dir, const TrainerOptions& options);
  // The same with TrainerOptions{config_path, overrides, resume, device}.
  Trainer(const std::string& data_dir, const std::string& run_dir, const std::string& config_path = "",
          const std::vector<std::string>& overrides = {}, bool resume = false, const std::string& device = "");
  ~Trainer();
  Trainer(Trainer&&) noexcept;
  Trainer& operator=(Trainer&&) noexcept;
  Trainer(const Trainer&) = delete;
  Trainer& operator=(const Trainer&) = delete;

  std::int64_t step() const;  // steps taken so far (from the checkpoint when resumed)
  const TrainerInfo& info() const;
  // Trains to the configured number of steps, or until *stop becomes true (then
  // last.safetensors holds the step reached); returns the best validation IoU. A non-finite
  // loss or gradient throws (nothing of that step is applied or written).
  double train(const TrainCallback& progress = {}, const std::atomic<bool>* stop = nullptr);
  const TrainResult& result() const;  // of the last train()
  std::string best_checkpoint() const;  // run_dir/best.safetensors

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace rayonet
