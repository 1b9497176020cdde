// The I/O floors that issue 13's end-to-end goals are measured against: what this machine's
// page cache and disk alone take for the bytes an `ilc update` or `ilc export` at 10^6 samples
// x 3 axes must make durable, with no arithmetic, no SQLite and no anonymous memory (the data
// come from one mapped file). Not a benchmark of ilc; README, "Performance", sets its figures
// beside these.
//
//   BM_UpdateIoFloor/72  the .npy update: map the 24 MB input (MAP_POPULATE, as ilc reads it),
//                        append 72 MB to a store file in 16 KiB writes (SQLite's page size) with
//                        a writeback kick every 8 MiB (as ilc does after each signal), then
//                        write the 24 MB output in 1 MiB writes on a second thread and fsync it
//                        while the store file is fdatasync'ed (ilc writes the output only after
//                        the last axis is learned), rename it over the old output and fsync the
//                        directory.
//   BM_ExportCsvIoFloor  the CSV export's 245 MB in 4 files, two files on each of two threads,
//                        each fsync'ed, then the directory.
//
// Files go to a scratch directory under $TMPDIR (default /tmp), which should be on the disk the
// store lives on; it is removed at the end. Wall time (UseRealTime).
#include <benchmark/benchmark.h>
#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace {

namespace fs = std::filesystem;

constexpr std::size_t MB = 1000000;
constexpr std::size_t page = 16384;                  // the store's SQLite page size
constexpr std::size_t kick = 8u << 20;               // a writeback kick per 8 MiB signal
constexpr std::size_t block = std::size_t{1} << 20;  // ilc's output writes

void check(bool ok, const char* what) {
  if (!ok) throw std::runtime_error(std::string("bench_io_floor: ") + what + " failed");
}

/// A scratch directory with a file of `bytes` pseudo-random bytes (an .npy input's size).
struct Scratch {
  fs::path dir;
  fs::path input;
  explicit Scratch(std::size_t bytes) {
    const char* tmp = std::getenv("TMPDIR");
    std::string pattern = std::string(tmp && *tmp ? tmp : "/tmp") + "/ilc-io-floor-XXXXXX";
    check(::mkdtemp(pattern.data()) != nullptr, "mkdtemp");
    dir = pattern;
    input = dir / "input.npy";
    std::vector<std::uint64_t> data(bytes / 8);
    std::uint64_t x = 0x9e3779b97f4a7c15ULL;
    for (auto& v : data) v = (x = x * 6364136223846793005ULL + 1442695040888963407ULL);
    const int fd = ::open(input.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    check(fd >= 0, "open input");
    check(::write(fd, data.data(), data.size() * 8) == static_cast<ssize_t>(data.size() * 8),
          "write input");
    ::fsync(fd);
    ::close(fd);
  }
  ~Scratch() {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
};

/// The mapped input, as ilc maps an .npy file.
struct Mapped {
  const char* data = nullptr;
  std::size_t size = 0;
  explicit Mapped(const fs::path& path) {
    const int fd = ::open(path.c_str(), O_RDONLY);
    check(fd >= 0, "open");
    struct stat st {};
    ::fstat(fd, &st);
    size = static_cast<std::size_t>(st.st_size);
    void* p = ::mmap(nullptr, size, PROT_READ, MAP_PRIVATE | MAP_POPULATE, fd, 0);
    ::close(fd);
    check(p != MAP_FAILED, "mmap");
    data = static_cast<const char*>(p);
  }
  ~Mapped() { ::munmap(const_cast<char*>(data), size); }
};

/// Writes `bytes` from `src` (cycled) to a new file in blocks of `chunk` and fsyncs it.
void write_file(const fs::path& path, const char* src, std::size_t src_size, std::size_t bytes,
                std::size_t chunk) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  check(fd >= 0, "open output");
  for (std::size_t at = 0; at < bytes; at += chunk) {
    const std::size_t n = std::min(chunk, bytes - at);
    check(::write(fd, src + at % (src_size - chunk), n) == static_cast<ssize_t>(n), "write");
  }
  check(::fsync(fd) == 0, "fsync");
  ::close(fd);
}

void fsync_dir(const fs::path& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  check(fd >= 0, "open directory");
  ::fsync(fd);
  ::close(fd);
}

void BM_UpdateIoFloor(benchmark::State& state) {
  const std::size_t store_bytes = static_cast<std::size_t>(state.range(0)) * MB;
  const std::size_t output_bytes = 24 * MB + 128;  // 10^6 x 3 float64 and the .npy header
  Scratch scratch(output_bytes);
  const fs::path store = scratch.dir / "store.db";
  const fs::path output = scratch.dir / "u.npy";
  const fs::path temporary = scratch.dir / ".u.npy.tmp";
  {  // an old output for the first rename to replace
    const Mapped in(scratch.input);
    write_file(output, in.data, in.size, output_bytes, block);
  }
  const int sf = ::open(store.c_str(), O_WRONLY | O_CREAT, 0644);
  check(sf >= 0, "open store");
  off_t end = 0;
  for (auto _ : state) {
    const Mapped in(scratch.input);
    for (std::size_t at = 0; at < store_bytes; at += page) {  // appended, as a trial's pages
      check(::pwrite(sf, in.data + at % (in.size - page), page, end) == static_cast<ssize_t>(page),
            "pwrite");
      end += static_cast<off_t>(page);
      if ((at + page) % kick == 0) ::sync_file_range(sf, 0, 0, SYNC_FILE_RANGE_WRITE);
    }
    std::thread out([&] { write_file(temporary, in.data, in.size, output_bytes, block); });
    check(::fdatasync(sf) == 0, "fdatasync");
    out.join();
    check(::rename(temporary.c_str(), output.c_str()) == 0, "rename");
    fsync_dir(scratch.dir);
  }
  ::close(sf);
  state.SetBytesProcessed(state.iterations() *
                          static_cast<std::int64_t>(store_bytes + output_bytes));
}

void BM_ExportCsvIoFloor(benchmark::State& state) {
  const std::size_t file_bytes = 245 * MB / 4;  // measured, applied, u_next, z_hat as CSV
  Scratch scratch(24 * MB);
  const fs::path dir = scratch.dir / "export";
  fs::create_directory(dir);
  for (auto _ : state) {
    const Mapped in(scratch.input);
    auto two = [&](int first) {
      for (int f = first; f < 4; f += 2)
        write_file(dir / ("signal" + std::to_string(f) + ".csv"), in.data, in.size, file_bytes,
                   block);
    };
    std::thread other(two, 1);
    two(0);
    other.join();
    fsync_dir(dir);
  }
  state.SetBytesProcessed(state.iterations() * static_cast<std::int64_t>(4 * file_bytes));
}

}  // namespace

BENCHMARK(BM_UpdateIoFloor)->Arg(72)->Iterations(10)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ExportCsvIoFloor)->Iterations(10)->UseRealTime()->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
