#include "files.hpp"

#include "errors.hpp"

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

namespace ilc::app {
namespace {

std::string errno_text() { return std::strerror(errno); }

std::filesystem::path parent_or_dot(const std::filesystem::path& path) {
  auto dir = path.parent_path();
  return dir.empty() ? std::filesystem::path(".") : dir;
}

}  // namespace

namespace {

[[noreturn]] void too_large(const std::filesystem::path& path, std::size_t max_bytes,
                            const std::string& what) {
  throw InputError(escaped(path.string()) + ": larger than " + std::to_string(max_bytes) +
                   " bytes, expected " + what);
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
      throw InputError(escaped(path.string()) + ": cannot read (" + errno_text() + ")");
    }
    if (got == 0) break;
    if (!regular) {
      if (const void* nul = std::memchr(buf, '\0', static_cast<std::size_t>(got)))
        throw InputError(
            escaped(path.string()) + ": byte " +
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
  if (fd < 0) throw InputError(escaped(path.string()) + ": cannot open (" + errno_text() + ")");
  if (::fstat(fd, &st) != 0 || S_ISDIR(st.st_mode)) {
    ::close(fd);
    throw InputError(escaped(path.string()) + ": is a directory, expected a file");
  }
  return fd;
}

}  // namespace

std::string escaped(std::string_view s) {
  static const char hex[] = "0123456789abcdef";
  std::string out;
  out.reserve(s.size());
  for (char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    switch (c) {
      case '\t':
        out += "\\t";
        break;
      case '\r':
        out += "\\r";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\\':
        out += "\\\\";
        break;
      default:
        if (c < 0x20 || c == 0x7f) {
          out += "\\x";
          out += hex[c >> 4];
          out += hex[c & 15];
        } else {
          out += ch;
        }
    }
  }
  return out;
}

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

void fault_point(const char* name) {
  const char* want = std::getenv("ILC_FAULT");
  if (want && std::strcmp(want, name) == 0) ::raise(SIGKILL);
}

void sync_directory(const std::filesystem::path& dir) {
  int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) throw Failure(dir.string() + ": cannot open directory (" + errno_text() + ")");
  int rc = ::fsync(fd);
  ::close(fd);
  if (rc != 0) throw Failure(dir.string() + ": fsync failed (" + errno_text() + ")");
}

void write_file_atomic(const std::filesystem::path& path, std::string_view contents) {
  write_file_atomic(path, std::vector<std::string_view>{contents});
}

void write_file_atomic(const std::filesystem::path& path, const std::vector<std::string_view>& parts) {
  const auto dir = parent_or_dot(path);
  std::string name = path.filename().string();
  name.insert(0, 1, '.');
  name += ".tmp-XXXXXX";
  std::string tmp = (dir / name).string();
  int fd = ::mkstemp(tmp.data());
  if (fd < 0) throw Failure(path.string() + ": cannot create a temporary file in " + dir.string() + " (" + errno_text() + ")");
  auto fail = [&](const std::string& what) {
    std::string why = errno_text();
    ::close(fd);
    ::unlink(tmp.c_str());
    throw Failure(path.string() + ": " + what + " (" + why + ")");
  };
  for (const auto contents : parts) {
    const char* p = contents.data();
    std::size_t left = contents.size();
    while (left > 0) {
      ssize_t put = ::write(fd, p, left);
      if (put < 0) {
        if (errno == EINTR) continue;
        fail("write failed");
      }
      p += put;
      left -= static_cast<std::size_t>(put);
    }
  }
  if (::fchmod(fd, 0644) != 0) fail("chmod failed");
  if (::fsync(fd) != 0) fail("fsync failed");
  if (::close(fd) != 0) {
    std::string why = errno_text();
    ::unlink(tmp.c_str());
    throw Failure(path.string() + ": close failed (" + why + ")");
  }
  fault_point("before-rename");
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    std::string why = errno_text();
    ::unlink(tmp.c_str());
    throw Failure(path.string() + ": rename failed (" + why + ")");
  }
  sync_directory(dir);
}

}  // namespace ilc::app
