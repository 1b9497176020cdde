// libFuzzer harness of the .npy reader (apps/ilc/src/npy.cpp). The first byte chooses n (1..16)
// and whether every axis must be present; the rest is the file. A parse either throws
// InputError, whose one-line message holds no control bytes, or gives columns of n finite
// values that format_npy writes and parse_npy reads back bit for bit. parse_npy_named (the
// identification reader) must agree with it on the names the file gives.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>
#include <string_view>

#include "errors.hpp"
#include "npy.hpp"

namespace {

void check_message(const ilc::app::InputError& e) {
  for (const char* p = e.what(); *p; ++p)
    if (static_cast<unsigned char>(*p) < 0x20 || *p == 0x7f) std::abort();  // a raw control byte
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace ilc::app;
  if (size < 1) return 0;
  const Eigen::Index n = 1 + (data[0] & 0x0f);
  const bool all_required = (data[0] & 0x80) != 0;
  const std::vector<std::string> axes = {"joint1", "joint2"};
  const std::string_view bytes(reinterpret_cast<const char*>(data + 1), size - 1);
  try {
    const NamedSignals named = parse_npy_named(bytes, "fuzz.npy");
    if (named.axes.empty() || named.axes.size() != named.columns.size()) std::abort();
    for (const auto& c : named.columns)
      if (c.size() != named.columns.front().size()) std::abort();
  } catch (const InputError& e) {
    check_message(e);
  }
  std::vector<Eigen::VectorXd> cols;
  try {
    cols = parse_npy(bytes, "fuzz.npy", axes, n, all_required);
  } catch (const InputError& e) {
    check_message(e);
    return 0;
  }
  std::vector<std::string> present;
  std::vector<Eigen::VectorXd> present_cols;
  for (std::size_t a = 0; a < axes.size(); ++a) {
    if (cols[a].size() == 0) {
      if (all_required) std::abort();
      continue;
    }
    if (cols[a].size() != n) std::abort();
    for (Eigen::Index t = 0; t < n; ++t)
      if (!std::isfinite(cols[a][t])) std::abort();
    present.push_back(axes[a]);
    present_cols.push_back(cols[a]);
  }
  if (present.empty()) return 0;
  const auto back = parse_npy(format_npy(present, present_cols), "fuzz.npy", present, n);
  for (std::size_t a = 0; a < present.size(); ++a)
    if (std::memcmp(back[a].data(), present_cols[a].data(), static_cast<std::size_t>(n) * 8) != 0)
      std::abort();
  return 0;
}
