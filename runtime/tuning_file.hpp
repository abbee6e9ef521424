// A device's tuning file: the profile `rayonet tune` measured fastest on one device, kept in
// rayonet's cache folder beside the program cache and loaded by every later Context on that
// device (choose_profile). It is keyed by device name, driver version and rayonet version, so
// a driver update or a new rayonet falls back to the built-in profile until tuned again.
//
//   {"device": "...", "driver_version": "...", "rayonet_version": "...",
//    "class": "cpu", "parameters": {"gemm_local": 0, ...}, "results": {...}}
//
// "class" and "parameters" are a profile file's (device_profile.hpp); "results" holds what the
// tuner measured, for people, and is not read back.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "runtime/device.hpp"
#include "runtime/device_profile.hpp"

namespace rayonet {

// <cache_dir()>/tuning/tuning-<hash of device name, driver version, rayonet version>.json
std::string tuning_file_path(const DeviceInfo& device);

// The profile of a tuning file, its origin "tuning file <path>". Throws Error naming the file
// when it cannot be read, is not a valid profile for the device (truncated, bad JSON, unknown
// parameters, values the device cannot run) or was written for another device, driver or
// rayonet version.
DeviceProfile read_tuning_file(const std::string& path, const DeviceInfo& device);

// Writes the tuning file of `device` (tuning_file_path) atomically: a temporary file in the
// same folder, flushed, then renamed over the old one. Returns its path; throws Error naming
// the file when it cannot be written.
std::string write_tuning_file(const DeviceInfo& device, const DeviceProfile& profile, const nlohmann::json& results);

}  // namespace rayonet
