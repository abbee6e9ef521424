#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <string>

#include "runtime/device.hpp"
#include "runtime/cl_error.hpp"

namespace rayonet {

TEST(Device, ListsAtLeastOneDeviceWithSaneProperties) {
  const auto devices = list_devices();
  ASSERT_FALSE(devices.empty());
  for (std::size_t i = 0; i < devices.size(); ++i) {
    const DeviceInfo& d = devices[i];
    EXPECT_EQ(d.index, static_cast<int>(i));
    EXPECT_FALSE(d.name.empty());
    EXPECT_GT(d.compute_units, 0u);
    EXPECT_GT(d.global_mem_bytes, 0u);
    EXPECT_GT(d.max_work_group_size, 0u);
    EXPECT_GE(d.opencl_c_major, 1);
    EXPECT_EQ(d.opencl_c_version.rfind("OpenCL C ", 0), 0u) << d.opencl_c_version;
  }
}

// Whether this process started with `name` in its environment (/proc/self/environ), and its value.
static bool initial_environment_has(const std::string& name, std::string& value) {
  std::ifstream in("/proc/self/environ", std::ios::binary);
  for (std::string entry; std::getline(in, entry, '\0');) {
    if (entry.rfind(name + "=", 0) == 0) {
      value = entry.substr(name.size() + 1);
      return true;
    }
  }
  return false;
}

TEST(Device, TurnsOffPoclWorkGroupSpecialisationUnlessTheUserSetIt) {
  list_devices();
  const char* now = std::getenv("POCL_WORK_GROUP_SPECIALIZATION");
  ASSERT_NE(now, nullptr);
  std::string at_start;
  if (initial_environment_has("POCL_WORK_GROUP_SPECIALIZATION", at_start))
    EXPECT_EQ(now, at_start);  // the user's choice is kept
  else
    EXPECT_STREQ(now, "0");
}

TEST(Device, SelectsByIndexTypeAndName) {
  const auto devices = list_devices();
  const DeviceInfo& first = devices.front();
  EXPECT_EQ(select_device("0").id, first.id);
  EXPECT_EQ(select_device(first.type_name()).type_name(), first.type_name());
  // A name substring in another case still matches.
  std::string part = first.name.substr(0, std::min<std::size_t>(first.name.size(), 6));
  for (char& c : part) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  EXPECT_EQ(select_device(part).id, first.id);
}

TEST(Device, DefaultPrefersGpuThenCpu) {
  unsetenv("RAYONET_DEVICE");
  const auto devices = list_devices();
  bool has_gpu = false;
  for (const auto& d : devices) has_gpu |= d.is_gpu;
  const DeviceInfo chosen = select_device("");
  EXPECT_EQ(chosen.is_gpu, has_gpu);
}

TEST(Device, BadSelectorListsTheDevicesThatExist) {
  const auto devices = list_devices();
  try {
    select_device("no-such-device-anywhere");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("no-such-device-anywhere"), std::string::npos) << msg;
    for (const auto& d : devices) EXPECT_NE(msg.find(d.name), std::string::npos) << msg;
  }
  EXPECT_THROW(select_device("999"), Error);
}

TEST(Device, EnvironmentSelectorIsUsedAndNamedInErrors) {
  setenv("RAYONET_DEVICE", "nosuch", 1);
  try {
    select_device("");
    unsetenv("RAYONET_DEVICE");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    unsetenv("RAYONET_DEVICE");
    EXPECT_NE(std::string(e.what()).find("RAYONET_DEVICE"), std::string::npos) << e.what();
  }
}

TEST(Errors, NamesOpenClErrorCodes) {
  EXPECT_EQ(cl_error_name(CL_OUT_OF_RESOURCES), "CL_OUT_OF_RESOURCES");
  EXPECT_EQ(cl_error_name(CL_INVALID_KERNEL_ARGS), "CL_INVALID_KERNEL_ARGS");
  EXPECT_EQ(cl_error_name(-12345), "CL_UNKNOWN_ERROR(-12345)");
  try {
    RAYONET_CL_CHECK(CL_INVALID_VALUE);
    FAIL();
  } catch (const ClError& e) {
    EXPECT_EQ(e.code(), CL_INVALID_VALUE);
    EXPECT_NE(std::string(e.what()).find("CL_INVALID_VALUE"), std::string::npos);
  }
  EXPECT_THROW(RAYONET_CL_CHECK(CL_MEM_OBJECT_ALLOCATION_FAILURE), OutOfMemoryError);
}

}  // namespace rayonet
