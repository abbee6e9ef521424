// A device profile: the class of device a kernel variant is tuned for and the -D parameters
// and local sizes each kernel family is built and launched with. The Context holds one; ops
// take their parameters from it, and the parameters reach programs through build options, so
// the program cache (keyed by source hash and options) keeps the variants apart.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "runtime/device.hpp"

namespace rayonet {

struct DeviceProfile {
  // "cpu": PoCL-on-a-CPU tuning (work-items as loops, caches instead of __local memory).
  // "gpu": work-group tiles staged in __local memory, wider groups.
  std::string device_class = "cpu";
  std::string origin;  // how it was chosen: "device type", "RAYONET_DEVICE_PROFILE=gpu", "file X"

  // GEMM (core/ops/gemm.cpp). gemm_local 0: gemm_tiled (kernels/gemm.cl), a TM x 32 register
  // tile per work-item; 1: gemm_local (kernels/gemm_local.cl), an MWG x NWG tile per group of
  // NDIMC x MDIMC work-items, KWG values of K at a time in __local memory.
  int gemm_local = 0;
  int gemm_mwg = 64, gemm_nwg = 64, gemm_kwg = 16, gemm_mdimc = 16, gemm_ndimc = 16;
  // gemm_tiled's work-groups of 8: along N by default (8 panels of op(B) against one row tile
  // of A, which stays in L1), along M (8 row tiles against one panel: a panel group) for a
  // product whose depth per split is at most gemm_panel_group_max_k (a panel that deep stays
  // in L1) or whose op(B) takes more than gemm_panel_group_min_b_kib KiB (it would not stay in
  // L2 from one row tile to the next). 0 turns a test off. Work-group shapes change no result.
  int gemm_panel_group_max_k = 320, gemm_panel_group_min_b_kib = 1536;
  // gemm_tiled accumulates its 8-row tile in passes over K of gemm_pass_rows rows (1, 2, 4 or
  // 8, kernels/gemm.cl's TM_PASS), so that a pass's accumulators (two float16 per row) fit the
  // vector registers: 8 where vectors hold 16 floats (AVX-512's 32 registers), 2 where they
  // hold fewer (AVX2's 16 registers would spill 8 rows' 32). Passes change no result. Measured
  // on PoCL (2-core AMD EPYC, AVX2), bench kernels' NT and NN 65536 x 256 x 256 products: one
  // pass of 8 rows 48-57 GFLOP/s, passes of 4 89-96, of 2 112-140 (OpenBLAS 126-136).
  int gemm_pass_rows = 8;
  // 3x3 stride-1 convolutions by Winograd's F(2x2, 3x3) (core/ops/conv2d_winograd.hpp) from
  // this many input channels on; 0: never. Measured on PoCL (2-core Xeon, AVX-512), the
  // ResNet-18 shapes alternated with im2col + GEMM in one process, kernels transformed once,
  // time against im2col + GEMM for 64, 128, 256 and 512 channels: batch 1 0.89-1.19x,
  // 0.68-0.82x, 0.63-0.68x, 0.73-0.79x; batch 8 1.03-1.11x, 0.77-0.80x, 0.52-0.53x, 0.50-0.51x;
  // 512 at batch 8 with the transform in the call (training) 0.86-0.89x. The weight gradient
  // by the same transforms from conv_winograd_weight_grad_min_channels on, batch 8: 0.67x, 0.54x,
  // 0.55x, 0.57x. The gpu profile keeps both values (not measured on a GPU).
  int conv_winograd_min_channels = 128, conv_winograd_weight_grad_min_channels = 64;
  // A forward (or stride-1 data gradient) that transforms its kernels in the call takes that
  // path only from this many output tiles on (N ceil(OH / 2) ceil(OW / 2)): the transform
  // writes 16 Cout Cin floats, which fewer tiles do not pay back. Measured as above with the
  // transform in the call: layer4 at batch 1 (16 tiles) 3.3-3.5x the column path's time,
  // layer3 at batch 1 (49) 1.05-1.14x, layer2 at batch 1 (196) 0.98-1.00x, layer4 at batch 8
  // (128) 0.86-0.89x. Kernels transformed once (inference) take the path whatever the tiles.
  int conv_winograd_min_tiles = 128;
  // The same convolutions by F(4x4, 3x3) (kernels/conv2d_winograd4.cl), which takes precedence,
  // from conv_winograd4_min_channels input channels (0: never) and conv_winograd4_min_tiles 4x4
  // output tiles on; conv_winograd4_min_tiles_per_call where the call transforms the kernels and
  // for the weight gradient (both write 36 Cout Cin floats). Measured as above (medians of 3-21
  // alternations), time against the path it replaces (im2col + GEMM for the forward at 64
  // channels, F(2x2, 3x3) otherwise): transformed once, batch 1, layer1-4 (196, 49, 16, 4
  // tiles) 0.72x, 0.68x, 0.85x, 1.88x; transformed in the call, batch 8 (1568, 392, 128, 32
  // tiles) 0.72x, 0.65x, 0.82x, 1.34x; layer4 at batch 16, 32 and 64 (64, 128, 256 tiles)
  // 0.98x, 0.83x, 0.73x; layer1-3 at batch 64 0.65x, 0.61x, 0.79x. The weight gradient, batch
  // 8: 0.82x, 0.81x, 0.85x, 1.23x; batch 64: 0.87x, 0.80x, 0.92x, 0.67x.
  int conv_winograd4_min_channels = 64, conv_winograd4_min_tiles = 16, conv_winograd4_min_tiles_per_call = 64;
  // The Winograd transforms store an output of at least this many KiB (V, dM or U, which the
  // products read next) past the caches, with non-temporal stores; 0: never. Measured on PoCL
  // (2-core Xeon, 2 x 2 MiB L2), F(4x4, 3x3) forwards at batch 8 alternated in one process:
  // see docs/BENCHMARKS.md.
  int streaming_store_min_kib = 4096;
  // Batch norm and CBN (kernels/batchnorm.cl, cbn.cl): VEC channels x ROWS_PER_ITEM rows per
  // elementwise work-item in norm_tile x norm_tile groups; per-channel kernels in groups of norm_local.
  int norm_vec = 8, norm_rows_per_item = 64, norm_tile = 8, norm_local = 64;
  // Channel reductions (kernels/reduce.cl): LANES work-items per planes group, VEC-float loads,
  // rows kernels in reduce_rows_local x reduce_rows_local groups. reduce_group 1: a planes
  // group combines its LANES results in __local memory and writes one partial per channel
  // (GROUP_REDUCE; reduce_lanes must be a power of two); 0: one partial per work-item.
  int reduce_lanes = 64, reduce_vec = 8, reduce_rows_local = 8, reduce_group = 0;
  // pool_row_kernels 1: ResNet's stem max pool (3x3, stride 2, padding 1) by kernels/pool.cl's
  // row kernels, a work-item per output row and plane, 8 output columns per vector step; 0:
  // the generic kernels, a work-item per pixel (the gpu class: neighbouring work-items on
  // neighbouring pixels). Measured on PoCL (2-core Xeon), batch 64: forward 0.48x, backward
  // 0.36x the generic kernels' time.
  int pool_row_kernels = 1;
  // Local sizes of the one-dimensional kernels.
  int pointwise_local = 256, sample_local = 64, sample_rays_local = 16, adam_local = 256;

  // Every parameter by name (the names a profile file uses), in a fixed order.
  std::vector<std::pair<std::string, int>> parameters() const;
  // Sets a parameter by name; throws Error for a name that is not one.
  void set(const std::string& name, int value);
  // Throws Error (naming `where`) when the parameters cannot run on the device: sizes that do
  // not divide, groups larger than the device allows, tiles larger than its __local memory.
  void check(const DeviceInfo& device, const std::string& where) const;
};

// The built-in profiles. cpu_profile sizes gemm_tiled's passes to the device's vector
// registers; gpu_profile picks 16 x 16 work-groups, or 8 x 8 when the device's group or
// __local limits are smaller.
DeviceProfile cpu_profile(const DeviceInfo& device);
DeviceProfile gpu_profile(const DeviceInfo& device);

// A profile file: {"class": "cpu" | "gpu", "parameters": {"gemm_mwg": 32, ...}}: the class's
// built-in profile with the given parameters replaced. Throws Error naming the file for an
// unreadable file, bad JSON, an unknown class or parameter, or parameters that cannot run.
DeviceProfile read_profile_file(const std::string& path, const DeviceInfo& device);

// A profile or tuning file's text, `where` naming it in the error when it cannot be read.
std::string read_profile_text(const std::string& path, const std::string& where);

// The profile of a profile file's JSON text, `where` naming it in errors (origin left empty).
// Keys other than "class" and "parameters" are errors unless listed in `other_keys`, which
// the caller reads itself (a tuning file's device fields).
DeviceProfile parse_profile_json(const std::string& text, const DeviceInfo& device, const std::string& where,
                                 const std::vector<std::string>& other_keys = {});

// The profile without a tuning file: RAYONET_DEVICE_PROFILE (cpu, gpu, or a profile file's
// path) when set, else gpu for GPUs and cpu for every other device. `rayonet tune` starts here.
DeviceProfile untuned_profile(const DeviceInfo& device);

// The profile a Context on `device` uses: RAYONET_DEVICE_PROFILE when set; else the device's
// tuning file (runtime/tuning_file.hpp) when there is one, written by `rayonet tune`; else
// untuned_profile. A tuning file that cannot be used is warned about on stderr (once per
// file and process) and left out.
DeviceProfile choose_profile(const DeviceInfo& device);

}  // namespace rayonet
