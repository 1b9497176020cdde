// libFuzzer harness of the job parser (apps/ilc/src/job.cpp parse_job): any text either parses
// or throws InputError; every other exception escapes and libFuzzer reports it as a crash.
#include <cstdint>
#include <string>

#include "errors.hpp"
#include "job.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const ilc::app::Job job = ilc::app::parse_job(text, "fuzz.yaml");
    (void)job.axis_names();
  } catch (const ilc::app::InputError&) {
  }
  return 0;
}
