// rayonet._rayonet: the public C++ API (include/rayonet/rayonet.hpp) for Python, wrapped by
// python/rayonet/__init__.py. Reconstruction and training release the GIL; progress
// callbacks take it back for the Python call. Every C++ error (std::runtime_error, which
// rayonet's errors derive from) becomes rayonet.Error with the C++ message.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <stdexcept>

#include "rayonet/rayonet.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace {

// A numpy view of a result's storage, kept alive by the Python result object. Empty vectors
// may have no storage, and numpy wants a pointer all the same.
template <class T>
nb::ndarray<nb::numpy, T> view(const T* data, std::initializer_list<std::size_t> shape, nb::handle owner) {
  static T no_data{};
  return nb::ndarray<nb::numpy, T>(data ? const_cast<T*>(data) : &no_data, shape, owner);
}

rayonet::ProgressCallback ray_progress(nb::handle callback) {
  if (callback.is_none()) return {};
  // A handle, not an object: the callback is copied and destroyed without the GIL, and the
  // caller's frame keeps it alive for the call.
  return [callback](std::int64_t done, std::int64_t total) {
    nb::gil_scoped_acquire gil;
    callback(done, total);
  };
}

nb::list devices() {
  nb::list out;
  for (const rayonet::Device& d : rayonet::devices()) {
    nb::dict device;
    device["index"] = d.index;
    device["name"] = d.name;
    device["platform"] = d.platform;
    device["vendor"] = d.vendor;
    device["type"] = d.type;
    device["driver_version"] = d.driver_version;
    device["opencl_c_version"] = d.opencl_c_version;
    device["compute_units"] = d.compute_units;
    device["global_mem_bytes"] = d.global_mem_bytes;
    device["selected"] = d.selected;
    out.append(device);
  }
  return out;
}

}  // namespace

NB_MODULE(_rayonet, m) {
  m.attr("__version__") = RAYONET_VERSION;
  static nb::exception<std::runtime_error> error(m, "Error", PyExc_RuntimeError);

  m.def("default_model_path", &rayonet::default_model_path, "first_dirs"_a = std::vector<std::string>{});
  m.def("devices", &devices);
  m.def("_set_build_worker_command", &rayonet::set_build_worker_command, "command"_a);
  m.def("_build_worker_command", &rayonet::build_worker_command);
  // Releases the GIL: a worker process does nothing else while it serves.
  m.def("_serve_build_requests", &rayonet::serve_build_requests, "device_index"_a, "cache_dir"_a,
        nb::call_guard<nb::gil_scoped_release>());

  nb::enum_<rayonet::Cutout>(m, "Cutout")
      .value("none", rayonet::Cutout::None)
      .value("rect", rayonet::Cutout::Rect)
      .value("border", rayonet::Cutout::Border);

  nb::class_<rayonet::ReconstructOptions>(m, "ReconstructOptions")
      .def(nb::init<>())
      .def_rw("resolution", &rayonet::ReconstructOptions::resolution)
      .def_rw("grid_size", &rayonet::ReconstructOptions::grid_size)
      .def_rw("threshold", &rayonet::ReconstructOptions::threshold)
      .def_rw("ray_batch", &rayonet::ReconstructOptions::ray_batch)
      .def_rw("scale", &rayonet::ReconstructOptions::scale)
      .def_rw("cutout", &rayonet::ReconstructOptions::cutout);

  nb::class_<rayonet::ReconstructionResult>(m, "Reconstruction")
      .def_prop_ro("vertices",
                   [](const rayonet::ReconstructionResult& r) {
                     return view(r.mesh.vertices.empty() ? nullptr : r.mesh.vertices.front().data(),
                                 {r.mesh.vertices.size(), 3}, nb::find(&r));
                   })
      .def_prop_ro("faces",
                   [](const rayonet::ReconstructionResult& r) {
                     return view(r.mesh.faces.empty() ? nullptr : r.mesh.faces.front().data(),
                                 {r.mesh.faces.size(), 3}, nb::find(&r));
                   })
      .def_prop_ro("probabilities",
                   [](const rayonet::ReconstructionResult& r) {
                     const auto s = static_cast<std::size_t>(r.resolution);
                     return view(r.probabilities.data(), {s, s, static_cast<std::size_t>(r.samples)}, nb::find(&r));
                   })
      .def_ro("resolution", &rayonet::ReconstructionResult::resolution)
      .def_ro("samples", &rayonet::ReconstructionResult::samples)
      .def_ro("depth_min", &rayonet::ReconstructionResult::depth_min)
      .def_ro("depth_max", &rayonet::ReconstructionResult::depth_max)
      .def_ro("network_ms", &rayonet::ReconstructionResult::network_ms)
      .def_ro("meshing_ms", &rayonet::ReconstructionResult::meshing_ms)
      .def("write", &rayonet::ReconstructionResult::write_mesh, "path"_a, nb::call_guard<nb::gil_scoped_release>());

  nb::class_<rayonet::Reconstructor>(m, "Reconstructor")
      .def(nb::init<const std::string&, const std::string&>(), "model"_a, "device"_a = "",
           nb::call_guard<nb::gil_scoped_release>())
      .def_prop_ro("device_name", &rayonet::Reconstructor::device_name)
      .def_prop_ro("image_size", &rayonet::Reconstructor::image_size)
      .def(
          "reconstruct_file",
          [](rayonet::Reconstructor& r, const std::string& path, const rayonet::ReconstructOptions& options,
             nb::handle progress) {
            const rayonet::ProgressCallback callback = ray_progress(progress);
            nb::gil_scoped_release release;
            return r.reconstruct(path, options, callback);
          },
          "path"_a, "options"_a, "progress"_a = nb::none())
      .def(
          "reconstruct_pixels",
          [](rayonet::Reconstructor& r, nb::ndarray<const float, nb::ndim<3>, nb::c_contig, nb::device::cpu> planar_rgb,
             const rayonet::ReconstructOptions& options, nb::handle progress) {
            if (planar_rgb.shape(0) != 3) throw std::invalid_argument("planar_rgb must be [3, height, width]");
            const std::vector<float> pixels(planar_rgb.data(), planar_rgb.data() + planar_rgb.size());
            const auto height = static_cast<int>(planar_rgb.shape(1)), width = static_cast<int>(planar_rgb.shape(2));
            const rayonet::ProgressCallback callback = ray_progress(progress);
            nb::gil_scoped_release release;
            return r.reconstruct(pixels, width, height, options, callback);
          },
          "planar_rgb"_a, "options"_a, "progress"_a = nb::none());

  nb::class_<rayonet::TrainProgress>(m, "TrainProgress")
      .def_ro("step", &rayonet::TrainProgress::step)
      .def_ro("steps", &rayonet::TrainProgress::steps)
      .def_ro("loss", &rayonet::TrainProgress::loss)
      .def_ro("grad_norm", &rayonet::TrainProgress::grad_norm)
      .def_ro("images_per_s", &rayonet::TrainProgress::images_per_s)
      .def_ro("rays_per_s", &rayonet::TrainProgress::rays_per_s)
      .def_ro("data_wait_share", &rayonet::TrainProgress::data_wait_share)
      .def_ro("eta_s", &rayonet::TrainProgress::eta_s)
      .def_ro("validated", &rayonet::TrainProgress::validated)
      .def_ro("val_loss", &rayonet::TrainProgress::val_loss)
      .def_ro("val_iou", &rayonet::TrainProgress::val_iou)
      .def_ro("best_val_iou", &rayonet::TrainProgress::best_val_iou);

  nb::class_<rayonet::Trainer>(m, "Trainer")
      .def(
          "__init__",
          [](rayonet::Trainer* t, const std::string& data_dir, const std::string& run_dir, const std::string& config_path,
             const std::vector<std::string>& overrides, bool resume, const std::string& device,
             const std::string& init_encoder) {
            rayonet::TrainerOptions options;
            options.config_path = config_path;
            options.overrides = overrides;
            options.resume = resume;
            options.device = device;
            options.init_encoder = init_encoder;
            nb::gil_scoped_release release;
            new (t) rayonet::Trainer(data_dir, run_dir, options);
          },
          "data_dir"_a, "run_dir"_a, "config_path"_a, "overrides"_a, "resume"_a, "device"_a, "init_encoder"_a)
      .def_prop_ro("step", &rayonet::Trainer::step)
      .def_prop_ro("best_checkpoint", &rayonet::Trainer::best_checkpoint)
      .def(
          "train",
          [](rayonet::Trainer& t, nb::handle progress) {
            rayonet::TrainCallback callback;
            if (!progress.is_none())
              callback = [progress](const rayonet::TrainProgress& p) {
                nb::gil_scoped_acquire gil;
                progress(p);
              };
            nb::gil_scoped_release release;
            return t.train(callback);
          },
          "progress"_a = nb::none());
}
