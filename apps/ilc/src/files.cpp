#include "files.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <climits>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <ostream>
#include <thread>

#include "errors.hpp"
#include "numbers.hpp"

namespace ilc::app {
namespace {

std::string errno_text() { return std::strerror(errno); }

constexpr std::size_t temp_suffix_length = 12;  // "." + name + ".tmp-XXXXXX" (write_file_atomic)

const char* file_kind(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  return "not a regular file";
}

/// True when the file starts with the SQLite header "SQLite format 3\0".
bool is_sqlite_file(const std::filesystem::path& path) {
  static constexpr char magic[16] = {'S', 'Q', 'L', 'i', 't', 'e', ' ', 'f',
                                     'o', 'r', 'm', 'a', 't', ' ', '3', '\0'};
  int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK | O_NOCTTY);
  if (fd < 0) return false;
  char head[16];
  ssize_t got = 0;
  do got = ::pread(fd, head, sizeof head, 0);
  while (got < 0 && errno == EINTR);
  ::close(fd);
  return got == static_cast<ssize_t>(sizeof head) && std::memcmp(head, magic, sizeof head) == 0;
}

bool same_file(const struct stat& a, const struct stat& b) {
  return a.st_dev == b.st_dev && a.st_ino == b.st_ino;
}

std::filesystem::path parent_or_dot(const std::filesystem::path& path) {
  auto dir = path.parent_path();
  return dir.empty() ? std::filesystem::path(".") : dir;
}

}  // namespace

namespace {

[[noreturn]] void too_large(const std::filesystem::path& path, std::size_t max_bytes,
                            const std::string& what) {
  throw InputError(escape_for_message(path.string()) + ": larger than " +
                   std::to_string(max_bytes) + " bytes, expected " + what);
}

// Reads fd to its end or to max_bytes + 1 bytes, whichever comes first. A device or FIFO that
// sends a NUL byte is refused at once (no text file holds one): `/dev/zero` fails in
// microseconds instead of filling the bound.
std::string read_bounded(int fd, const std::filesystem::path& path, std::size_t max_bytes,
                         const std::string& what, bool regular, std::size_t size_hint) {
  std::string data;
  if (regular) data.reserve(std::min(size_hint, max_bytes));
  char buf[1 << 16];
  for (;;) {
    const std::size_t want =
        std::min(sizeof buf, max_bytes + 1 - std::min(data.size(), max_bytes + 1));
    if (want == 0) too_large(path, max_bytes, what);
    ssize_t got = ::read(fd, buf, want);
    if (got < 0) {
      if (errno == EINTR) continue;
      throw InputError(escape_for_message(path.string()) + ": cannot read (" + errno_text() + ")");
    }
    if (got == 0) break;
    if (!regular) {
      if (const void* nul = std::memchr(buf, '\0', static_cast<std::size_t>(got)))
        throw InputError(
            escape_for_message(path.string()) + ": byte " +
            std::to_string(data.size() +
                           static_cast<std::size_t>(static_cast<const char*>(nul) - buf) + 1) +
            " is a NUL, expected " + what);
    }
    data.append(buf, static_cast<std::size_t>(got));
  }
  if (data.size() > max_bytes) too_large(path, max_bytes, what);
  return data;
}

// Opens path for reading (a FIFO waits for its writer, as any reader would); refuses directories.
int open_for_reading(const std::filesystem::path& path, struct stat& st) {
  int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0)
    throw InputError(escape_for_message(path.string()) + ": cannot open (" + errno_text() + ")");
  if (::fstat(fd, &st) != 0 || S_ISDIR(st.st_mode)) {
    ::close(fd);
    throw InputError(escape_for_message(path.string()) + ": is a directory, expected a file");
  }
  return fd;
}

}  // namespace

std::string read_file(const std::filesystem::path& path, std::size_t max_bytes,
                      const std::string& what) {
  struct stat st {};
  int fd = open_for_reading(path, st);
  const bool regular = S_ISREG(st.st_mode);
  if (regular && static_cast<std::uint64_t>(st.st_size) > max_bytes) {
    ::close(fd);
    too_large(path, max_bytes, what);
  }
  try {
    std::string data =
        read_bounded(fd, path, max_bytes, what, regular, static_cast<std::size_t>(st.st_size));
    ::close(fd);
    return data;
  } catch (...) {
    ::close(fd);
    throw;
  }
}

MappedFile::MappedFile(const std::filesystem::path& path, std::size_t max_bytes,
                       const std::string& what) {
  struct stat st {};
  int fd = open_for_reading(path, st);
  const bool regular = S_ISREG(st.st_mode);
  if (regular && static_cast<std::uint64_t>(st.st_size) > max_bytes) {
    ::close(fd);
    too_large(path, max_bytes, what);
  }
  // Only a regular file of known size is mapped: a device or FIFO has no size to bound a map.
  if (regular && st.st_size >= (1 << 20)) {
    void* p = ::mmap(nullptr, static_cast<std::size_t>(st.st_size), PROT_READ,
                     MAP_PRIVATE | MAP_POPULATE, fd, 0);
    if (p != MAP_FAILED) {
      data_ = static_cast<const char*>(p);
      size_ = static_cast<std::size_t>(st.st_size);
      ::madvise(p, size_, MADV_SEQUENTIAL);
    }
  }
  if (!data_) {
    try {
      copy_ =
          read_bounded(fd, path, max_bytes, what, regular, static_cast<std::size_t>(st.st_size));
    } catch (...) {
      ::close(fd);
      throw;
    }
  }
  ::close(fd);
}

MappedFile::~MappedFile() {
  if (data_) ::munmap(const_cast<char*>(data_), size_);
}

#ifdef ILC_FAULT_INJECTION
void fault_point(const char* name) {
  const char* want = std::getenv("ILC_FAULT");
  if (want && std::strcmp(want, name) == 0) ::raise(SIGKILL);
}
#endif

void sync_directory(const std::filesystem::path& dir) {
  int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) throw Failure(dir.string() + ": cannot open directory (" + errno_text() + ")");
  int rc = ::fsync(fd);
  ::close(fd);
  if (rc != 0) throw Failure(dir.string() + ": fsync failed (" + errno_text() + ")");
}

OutputFile check_output(const std::filesystem::path& path, const char* option,
                        const std::vector<ProtectedFile>& protect) {
  namespace fs = std::filesystem;
  const std::string shown = std::string(option) + " " + escape_for_message(path.string());
  auto refuse = [&](const std::string& why) { throw InputError(shown + ": " + why); };
  if (path.empty()) throw InputError(std::string(option) + " '': empty path, expected a file name");

  // A symbolic link is written through: its final target is the file replaced.
  fs::path target = path;
  for (int hops = 0;; ++hops) {
    struct stat lst {};
    if (::lstat(target.c_str(), &lst) != 0 || !S_ISLNK(lst.st_mode)) break;
    if (hops == 40) refuse("too many levels of symbolic links, expected a link to a file");
    std::error_code ec;
    const fs::path link = fs::read_symlink(target, ec);
    if (ec) refuse("cannot read the symbolic link (" + ec.message() + ")");
    target = link.is_absolute() ? link : parent_or_dot(target) / link;
  }
  const std::string name = target.filename().string();
  if (name.empty() || name == "." || name == "..") refuse("is a directory, expected a file name");

  const fs::path dir = parent_or_dot(target);
  struct stat dst {};
  if (::stat(dir.c_str(), &dst) != 0 || !S_ISDIR(dst.st_mode))
    refuse("directory " + escape_for_message(dir.string()) +
           " does not exist, expected an existing directory");
  if (::access(dir.c_str(), W_OK | X_OK) != 0)
    refuse("directory " + escape_for_message(dir.string()) + " is not writable (" + errno_text() +
           ")");
  long name_max = ::pathconf(dir.c_str(), _PC_NAME_MAX);
  if (name_max <= 0) name_max = NAME_MAX;
  if (name.size() + temp_suffix_length > static_cast<std::size_t>(name_max))
    refuse("the file name is " + std::to_string(name.size()) + " bytes long, expected at most " +
           std::to_string(static_cast<std::size_t>(name_max) - temp_suffix_length) +
           " (with its temporary sibling's 12 extra bytes, the directory allows " +
           std::to_string(name_max) + ")");

  struct stat st {};
  const bool exists = ::stat(target.c_str(), &st) == 0;
  if (exists) {
    if (!S_ISREG(st.st_mode))
      refuse(std::string("is ") + file_kind(st.st_mode) +
             ", expected a regular file or a new name");
    if (is_sqlite_file(target))
      refuse(
          "is an SQLite database (an ilc store?), expected a signal file to replace; refusing to "
          "overwrite it");
  }
  std::error_code ec;
  const fs::path target_abs = fs::weakly_canonical(target, ec);
  for (const auto& p : protect) {
    if (p.path.empty()) continue;
    struct stat pst {};
    bool same = false;
    if (exists && ::stat(p.path.c_str(), &pst) == 0) {
      same = same_file(st, pst);
    } else if (!exists) {
      // Not there yet (init's --store): compare the resolved names.
      std::error_code ec2;
      same = !ec && fs::weakly_canonical(p.path, ec2) == target_abs && !ec2;
    }
    if (same)
      refuse("is " + p.what + " (" + escape_for_message(p.path.string()) +
             "), expected a different file for the output");
  }
  return OutputFile{path, target};
}

StoreLock::StoreLock(const std::filesystem::path& store, std::ostream& err) {
  std::error_code ec;
  std::filesystem::path real = std::filesystem::weakly_canonical(store, ec);
  if (ec) real = store;
  path_ = real;
  path_ += ".lock";
  fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0644);
  if (fd_ < 0) {
    // No write access where the store lives is the user's to fix (exit 2), like a read-only
    // store file; anything else is a failure.
    const int e = errno;
    const std::string why = std::strerror(e);
    if (e == EACCES || e == EROFS || e == EPERM)
      throw InputError(
          store.string() + ": cannot open the store for reading and writing (its lock file " +
          path_.string() + ": " + why + "), expected write access to the store's directory");
    throw Failure(store.string() + ": cannot open its lock file " + path_.string() + " (" + why +
                  ")");
  }
  auto try_lock = [&] {
    struct flock fl {};
    fl.l_type = F_WRLCK;
    fl.l_whence = SEEK_SET;
    if (::fcntl(fd_, F_SETLK, &fl) == 0) return true;
    if (errno == EACCES || errno == EAGAIN || errno == EINTR) return false;
    const std::string why = errno_text();
    ::close(fd_);
    throw Failure(store.string() + ": cannot lock " + path_.string() + " (" + why + ")");
  };
  auto holder = [&]() -> std::string {
    struct flock q {};
    q.l_type = F_WRLCK;
    q.l_whence = SEEK_SET;
    if (::fcntl(fd_, F_GETLK, &q) == 0 && q.l_type != F_UNLCK && q.l_pid > 0)
      return "pid " + std::to_string(q.l_pid);
    return "pid unknown";
  };
  if (try_lock()) return;

  double timeout = 30.0;
  if (const char* env = std::getenv("ILC_LOCK_TIMEOUT")) {
    const auto v = parse_number(env);
    if (v && std::isfinite(*v) && *v >= 0.0) timeout = *v;
  }
  // One write: std::cerr writes each << on its own, and a reader of the log (a test polling
  // it) could see half the line.
  err << ("ilc: note: waiting for " + escape_for_message(store.string()) + ": another process (" +
          holder() + ") is changing it\n");
  err.flush();
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout);
  for (;;) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    if (try_lock()) return;
    if (std::chrono::steady_clock::now() >= deadline) break;
  }
  const std::string who = holder();
  ::close(fd_);
  throw Failure(
      escape_for_message(store.string()) + ": locked by another process (" + who + ") for " +
      format_number(timeout) +
      " s, expected it to finish; nothing done (ILC_LOCK_TIMEOUT sets the wait in seconds)");
}

StoreLock::~StoreLock() {
  if (fd_ >= 0) ::close(fd_);
}

void write_file_atomic(const std::filesystem::path& path, std::string_view contents) {
  write_file_atomic(path, std::vector<std::string_view>{contents});
}

void write_file_atomic(const std::filesystem::path& path,
                       const std::vector<std::string_view>& parts) {
  AtomicFileWriter file(path);
  for (const auto contents : parts) file.write(contents);
  file.commit();
}

namespace {

/// A name for the temporary sibling of path that does not exist yet: ".NAME.tmp-XXXXXX".
std::string temporary_name(const std::filesystem::path& dir, const std::filesystem::path& path) {
  static constexpr char letters[] =
      "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789";
  std::uint64_t x =
      static_cast<std::uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count()) ^
      (static_cast<std::uint64_t>(::getpid()) << 32);
  std::string name = path.filename().string();
  name.insert(0, 1, '.');
  name += ".tmp-XXXXXX";
  for (std::size_t i = name.size() - 6; i < name.size(); ++i) {
    x = x * 6364136223846793005ULL + 1442695040888963407ULL;
    name[i] = letters[(x >> 33) % (sizeof letters - 1)];
  }
  return (dir / name).string();
}

/// Bytes between two writeback starts of a large output (AtomicFileWriter::write).
constexpr std::uint64_t writeback_chunk = std::uint64_t{8} << 20;

}  // namespace

AtomicFileWriter::AtomicFileWriter(const std::filesystem::path& path)
    : path_(path), dir_(parent_or_dot(path)) {
  fd_ = ::open(dir_.c_str(), O_TMPFILE | O_WRONLY | O_CLOEXEC, 0600);
  if (fd_ >= 0) return;
  // No O_TMPFILE on this file system: a named temporary file.
  std::string name = path.filename().string();
  name.insert(0, 1, '.');
  name += ".tmp-XXXXXX";
  tmp_ = (dir_ / name).string();
  fd_ = ::mkstemp(tmp_.data());
  if (fd_ < 0)
    throw Failure(path.string() + ": cannot create a temporary file in " + dir_.string() + " (" +
                  errno_text() + ")");
}

AtomicFileWriter::~AtomicFileWriter() {
  if (fd_ >= 0) {
    ::close(fd_);
    if (!tmp_.empty()) ::unlink(tmp_.c_str());
  }
}

void AtomicFileWriter::fail(const std::string& what) {
  std::string why = errno_text();
  ::close(fd_);
  fd_ = -1;
  if (!tmp_.empty()) ::unlink(tmp_.c_str());
  throw Failure(path_.string() + ": " + what + " (" + why + ")");
}

void AtomicFileWriter::write(std::string_view contents) {
  const char* p = contents.data();
  std::size_t left = contents.size();
  while (left > 0) {
    ssize_t put = ::write(fd_, p, left);
    if (put < 0) {
      if (errno == EINTR) continue;
      fail("write failed");
    }
    p += put;
    left -= static_cast<std::size_t>(put);
    written_ += static_cast<std::uint64_t>(put);
  }
  // Start the writeback of what is complete, so that it overlaps the formatting of the rest
  // (a hint: errors surface in the fsync of sync()).
  if (written_ - flushed_ >= writeback_chunk) {
    ::sync_file_range(fd_, static_cast<off_t>(flushed_), static_cast<off_t>(written_ - flushed_),
                      SYNC_FILE_RANGE_WRITE);
    flushed_ = written_;
  }
}

void AtomicFileWriter::sync() {
  if (synced_) return;
  if (::fchmod(fd_, 0644) != 0) fail("chmod failed");
  if (::fsync(fd_) != 0) fail("fsync failed");
  synced_ = true;
}

void AtomicFileWriter::commit() {
  sync();
  if (tmp_.empty()) {
    // Give the unnamed file a name beside path (linkat through /proc, which needs no
    // privilege), then rename that over path as below.
    const std::string self = "/proc/self/fd/" + std::to_string(fd_);
    for (int attempt = 0;; ++attempt) {
      tmp_ = temporary_name(dir_, path_);
      if (::linkat(AT_FDCWD, self.c_str(), AT_FDCWD, tmp_.c_str(), AT_SYMLINK_FOLLOW) == 0) break;
      const bool taken = errno == EEXIST && attempt < 100;
      if (!taken) {
        tmp_.clear();
        fail("cannot name the temporary file in " + dir_.string());
      }
    }
  }
  const int fd = fd_;
  fd_ = -1;
  if (::close(fd) != 0) {
    std::string why = errno_text();
    ::unlink(tmp_.c_str());
    throw Failure(path_.string() + ": close failed (" + why + ")");
  }
  ILC_FAULT_POINT("before-rename");
  if (::rename(tmp_.c_str(), path_.c_str()) != 0) {
    std::string why = errno_text();
    ::unlink(tmp_.c_str());
    throw Failure(path_.string() + ": rename failed (" + why + ")");
  }
  sync_directory(dir_);
}

}  // namespace ilc::app
