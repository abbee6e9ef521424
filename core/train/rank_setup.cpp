#include "core/train/rank_setup.hpp"

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "runtime/device.hpp"

namespace rayonet {

std::string rank_device(const std::string& selector, const Communicator& comm) {
  if (selector.find(',') != std::string::npos) {
    std::vector<std::string> parts;
    for (std::size_t at = 0;;) {
      const std::size_t comma = selector.find(',', at);
      parts.push_back(selector.substr(at, comma == std::string::npos ? std::string::npos : comma - at));
      if (comma == std::string::npos) break;
      at = comma + 1;
    }
    return parts[static_cast<std::size_t>(comm.local_rank()) % parts.size()];
  }
  const char* env = std::getenv("RAYONET_DEVICE");
  if (!selector.empty() || (env && *env) || comm.size() == 1) return selector;
  std::vector<DeviceInfo> gpus, cpus;
  for (const DeviceInfo& d : list_devices()) (d.is_gpu ? gpus : cpus).push_back(d);
  const std::vector<DeviceInfo>& pool = gpus.empty() ? cpus : gpus;
  if (pool.empty()) return selector;
  return std::to_string(pool[static_cast<std::size_t>(comm.local_rank()) % pool.size()].index);
}

TrainConfig shared_config(Communicator& comm, const std::function<TrainConfig()>& resolve) {
  if (comm.size() == 1) return resolve();
  std::string text = comm.rank() == 0 ? to_json_text(resolve()) : std::string();
  std::uint64_t length = text.size();
  comm.broadcast(&length, sizeof length, 0, "broadcast of the config");
  text.resize(static_cast<std::size_t>(length));
  comm.broadcast(text.data(), text.size(), 0, "broadcast of the config");
  return train_config_from_json_text(text, "rank 0's config");
}

void run_or_end_job(Communicator& comm, const std::function<void()>& work) {
  if (comm.size() == 1) return work();
  try {
    work();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "\nrayonet train: rank %d of %d: %s\nrayonet train: ending all %d ranks\n", comm.rank(),
                 comm.size(), e.what(), comm.size());
    comm.abort(1);
  }
}

}  // namespace rayonet
