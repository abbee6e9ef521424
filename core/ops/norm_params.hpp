// The launch parameters batch norm and CBN (kernels/batchnorm.cl, kernels/cbn.cl) take from
// the device profile: VEC and ROWS_PER_ITEM of their elementwise kernels, which run in groups
// of tile x tile work-items; per-channel kernels run in groups of `local`.
#pragma once

#include <cstddef>
#include <string>

#include "runtime/context.hpp"

namespace rayonet {

struct NormParams {
  int vec, rows_per_item;
  std::size_t tile, local;
  std::string options;  // the -D options of VEC and ROWS_PER_ITEM
};

// The -D options batchnorm.cl and cbn.cl are compiled with on a device of profile `p`.
inline std::string norm_options(const DeviceProfile& p) {
  return "-DVEC=" + std::to_string(p.norm_vec) + " -DROWS_PER_ITEM=" + std::to_string(p.norm_rows_per_item);
}

inline NormParams norm_params(const Context& ctx) {
  const DeviceProfile& p = ctx.profile();
  return {p.norm_vec, p.norm_rows_per_item, static_cast<std::size_t>(p.norm_tile),
          static_cast<std::size_t>(p.norm_local), norm_options(p)};
}

}  // namespace rayonet
