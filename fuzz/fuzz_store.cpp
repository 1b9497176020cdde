// libFuzzer harness of the store loader (apps/ilc/src/store.cpp) over a store file's bytes: the
// bytes are written to a temporary file, opened as a store and everything an update, history or
// export reads is loaded (job, references, trials, history, the last active trial with its
// signals, the duplicate search). Only InputError (not a store) and Failure (a damaged store)
// may come out; any other exception escapes and libFuzzer reports it as a crash.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <fstream>
#include <string>

#include "errors.hpp"
#include "store.hpp"

namespace {

// In /dev/shm when there is one (no disk journaling per input), else /tmp.
const std::string& store_path() {
  static const std::string path =
      std::string(::access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp") + "/ilc-fuzz-store-" +
      std::to_string(::getpid()) + ".db";
  return path;
}

void load_everything(ilc::app::Store::Access access) {
  using namespace ilc::app;
  Store store(store_path(), access);
  (void)store.job_yaml();
  (void)store.job_source();
  const auto refs = store.references();
  (void)store.trials();
  (void)store.history();
  if (const auto last = store.last_active_trial()) {
    const auto records = store.load(last->trial, store.axes(), true);
    std::vector<Eigen::VectorXd> measured;
    for (const auto& r : records) measured.push_back(r.measured);
    (void)store.find_measured(hash_signals(measured), measured);
    (void)store.trial_at(last->iteration);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string& path = store_path();
  for (const auto access :
       {ilc::app::Store::Access::read_only, ilc::app::Store::Access::read_write}) {
    std::remove(path.c_str());  // a fresh inode for each open
    {
      std::ofstream f(path, std::ios::binary | std::ios::trunc);
      f.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
    }
    std::remove((path + "-journal").c_str());
    try {
      load_everything(access);
    } catch (const ilc::app::InputError&) {
    } catch (const ilc::app::Failure&) {
    }
  }
  std::remove(path.c_str());
  std::remove((path + "-journal").c_str());
  return 0;
}
