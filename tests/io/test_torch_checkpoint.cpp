// The PyTorch checkpoint reader against files torch.save wrote (tests/reference/
// make_torch_fixtures.py, in both formats), and the hostile files it must refuse.
#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <map>

#include "core/io/torch_checkpoint.hpp"
#include "runtime/error.hpp"
#include "tests/testing.hpp"

namespace rayonet {

namespace {

using testing::error_of;

const std::string kDir = std::string(RAYONET_SOURCE_DIR) + "/tests/fixtures/torch/";

// Every tensor of `want` is in `got` with the same dtype, shape and values, and nothing else is.
void expect_same_tensors(const TensorFile& got, const TensorFile& want) {
  ASSERT_EQ(got.tensors.size(), want.tensors.size());
  for (const HostTensor& w : want.tensors) {
    const HostTensor* g = got.find(w.name);
    ASSERT_NE(g, nullptr) << w.name;
    EXPECT_EQ(g->dtype, w.dtype) << w.name;
    EXPECT_EQ(g->shape, w.shape) << w.name;
    EXPECT_EQ(g->values, w.values) << w.name;
    EXPECT_EQ(g->ints, w.ints) << w.name;
  }
}

std::string file_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// A legacy-format file around `main`, a hand-written main pickle, with no storages.
std::string legacy_file(const std::string& main) {
  const std::string magic =
      std::string("\x80\x02\x8a\x0a", 4) + std::string("\x6c\xfc\x9c\x46\xf9\x20\x6a\xa8\x50\x19", 10) + ".";
  const std::string protocol("\x80\x02M\xe9\x03.", 6);
  const std::string info = std::string("\x80\x02}X\x0d\x00\x00\x00", 8) + "little_endian\x88s.";
  const std::string keys = "\x80\x02].";
  return magic + protocol + info + main + keys;
}

}  // namespace

TEST(TorchCheckpoint, BothFormatsGiveTheStateDictTorchSaved) {
  const TensorFile want = load_safetensors(kDir + "tiny_state_dict.safetensors");
  for (const std::string name : {"tiny_occnet.pt", "tiny_occnet_legacy.pt"}) {
    SCOPED_TRACE(name);
    const TorchCheckpoint ckpt = read_torch_checkpoint(kDir + name);
    const PickleValue* model = ckpt.root().find("model");
    ASSERT_NE(model, nullptr);
    expect_same_tensors(ckpt.tensors(*model), want);
    // The Occupancy Networks layout's other entries come through as plain values.
    ASSERT_NE(ckpt.root().find("it"), nullptr);
    EXPECT_EQ(ckpt.root().find("it")->integer, 3400);
    EXPECT_EQ(ckpt.root().find("loss_val_best")->real, 0.25);
    ASSERT_NE(ckpt.root().find("optimizer"), nullptr);
    EXPECT_NE(ckpt.root().find("optimizer")->find("param_groups"), nullptr);
  }
  // The legacy file carries Adam's moments: tensors nested in the optimizer state.
  const TorchCheckpoint legacy = read_torch_checkpoint(kDir + "tiny_occnet_legacy.pt");
  const PickleValue* state = legacy.root().find("optimizer")->find("state");
  ASSERT_NE(state, nullptr);
  ASSERT_FALSE(state->entries.empty());
  const PickleValue* moment = state->entries[0].second->find("exp_avg");
  ASSERT_NE(moment, nullptr);
  EXPECT_TRUE(TorchCheckpoint::is_tensor(*moment));
}

TEST(TorchCheckpoint, ViewsAreMadeContiguousAndDtypesConverted) {
  // Shared storages, a transpose, offset slices, a column, a scalar, fp16, fp64 and int64.
  const TensorFile want = load_safetensors(kDir + "views.safetensors");
  for (const std::string name : {"views.pt", "views_legacy.pt"}) {
    SCOPED_TRACE(name);
    const TorchCheckpoint ckpt = read_torch_checkpoint(kDir + name);
    expect_same_tensors(ckpt.tensors(ckpt.root()), want);
  }
}

TEST(TorchCheckpoint, ReadsFromABuffer) {
  const TorchCheckpoint ckpt = read_torch_checkpoint_bytes(file_bytes(kDir + "views.pt"), "views buffer");
  expect_same_tensors(ckpt.tensors(ckpt.root()), load_safetensors(kDir + "views.safetensors"));
}

TEST(TorchCheckpoint, RefusesHostileFilesByName) {
  const std::map<std::string, std::string> expected = {
      {"hostile_os_system.pt", "global 'posix.system' is not allowed"},
      {"hostile_unknown_global.pt", "global 'collections.Counter' is not allowed"},
      {"hostile_view_outside.pt", "reaches outside its storage"},
      {"hostile_huge_storage.pt", "claims 1099511627776 FloatStorage elements (4398046511104 bytes) but member"},
      {"hostile_huge_storage_legacy.pt",
       "claims 1099511627776 FloatStorage elements (4398046511104 bytes) but the rest of the file holds only 16"},
      {"hostile_truncated.pt", "cannot be opened as a zip archive"},
      {"hostile_truncated_legacy.pt", "but the rest of the file holds only"},
  };
  for (const auto& [name, problem] : expected) {
    SCOPED_TRACE(name);
    const std::string message = error_of([&] { read_torch_checkpoint(kDir + name); });
    EXPECT_NE(message.find(problem), std::string::npos) << message;
    EXPECT_NE(message.find(name), std::string::npos) << message;  // the file is named
  }
}

TEST(TorchCheckpoint, RefusesOpcodesAndReductionsAStateDictDoesNotUse) {
  const std::map<std::string, std::string> expected = {
      // FRAME (protocol 4) is not an opcode torch.save's protocol 2 writes.
      {std::string("\x80\x02\x95", 3), "pickle opcode 0x95 is not supported"},
      {"\x80\x02" "ctorch\nFloatStorage\n)R.", "REDUCE of torch.FloatStorage is not allowed"},
      {"\x80\x02" "]}b.", "BUILD on a list of 0 is not allowed"},
      {"\x80\x02" "X\xff\xff\xff\x7f", "the pickle is truncated"},
      {"\x80\x02" "h\x05.", "memo entry 5 was never stored"},
      {"\x80\x02" "K\x01K\x02.", "STOP with 2 values on the stack"},
  };
  for (const auto& [main, problem] : expected) {
    SCOPED_TRACE(problem);
    const std::string message = error_of([&] { read_torch_checkpoint_bytes(legacy_file(main), "'hostile'"); });
    EXPECT_NE(message.find(problem), std::string::npos) << message;
  }
  EXPECT_NE(error_of([] { read_torch_checkpoint_bytes("not a checkpoint", "'text'"); }).find("neither a zip-format"),
            std::string::npos);
}

}  // namespace rayonet
