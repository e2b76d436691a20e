// libFuzzer target for the safetensors reader and the checkpoint loader on top of it
// (dgcs/nn/safetensors.h, dgcs/nn/checkpoint.h; docs/nn.md). Any input may be refused, but only
// with a dgcs::Error whose message is valid UTF-8 and starts with "safetensors: " or
// "checkpoint: "; any other exception, crash, leak or undefined behaviour is a bug. What is
// accepted must survive the round trip: encoded and decoded again it is accepted and the same.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <string>

#include "dgcs/error.h"
#include "dgcs/nn/checkpoint.h"
#include "dgcs/nn/safetensors.h"

namespace {

[[noreturn]] void bug(const char* what, const std::string& detail) {
  std::fprintf(stderr, "fuzz_safetensors: %s: %s\n", what, detail.c_str());
  std::abort();
}

void check_message(const std::string& m, const char* prefix) {
  if (m.empty()) bug("empty error message", m);
  (void)nlohmann::json(m).dump();  // throws (a bug: uncaught) on invalid UTF-8
  if (m.rfind(prefix, 0) != 0 && m.rfind("safetensors: ", 0) != 0) bug("error message without its prefix", m);
}

bool same(const dgcs::nn::SafetensorsFile& a, const dgcs::nn::SafetensorsFile& b) {
  if (a.metadata != b.metadata || a.tensors.size() != b.tensors.size()) return false;
  for (std::size_t i = 0; i < a.tensors.size(); ++i) {
    const auto &s = a.tensors[i], &t = b.tensors[i];
    if (s.name != t.name || s.dtype != t.dtype || s.shape != t.shape || s.bytes != t.bytes) return false;
  }
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  dgcs::nn::SafetensorsFile file;
  try {
    file = dgcs::nn::decode_safetensors(bytes);
  } catch (const dgcs::Error& e) {
    check_message(e.what(), "safetensors: ");
    return 0;
  }
  const std::string once = dgcs::nn::encode_safetensors(file);  // must not throw for an accepted file
  const dgcs::nn::SafetensorsFile again = dgcs::nn::decode_safetensors(once);
  if (!same(file, again)) bug("safetensors round trip changed the file", std::to_string(size) + " bytes");
  if (dgcs::nn::encode_safetensors(again) != once) bug("safetensors encoding is not stable", std::to_string(size) + " bytes");

  dgcs::nn::Checkpoint ckpt;
  try {
    ckpt = dgcs::nn::checkpoint_from_safetensors(file);
  } catch (const dgcs::Error& e) {
    check_message(e.what(), "checkpoint: ");
    return 0;
  }
  const std::string c1 = dgcs::nn::encode_checkpoint(ckpt);  // must not throw for an accepted checkpoint
  const std::string c2 = dgcs::nn::encode_checkpoint(dgcs::nn::decode_checkpoint(c1));
  if (c1 != c2) bug("checkpoint round trip changed the file", std::to_string(size) + " bytes");
  return 0;
}
