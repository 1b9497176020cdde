#include "files.hpp"

#include "errors.hpp"

#include <cerrno>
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

std::string read_file(const std::filesystem::path& path) {
  int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw InputError(path.string() + ": cannot open (" + errno_text() + ")");
  struct stat st {};
  if (::fstat(fd, &st) != 0 || S_ISDIR(st.st_mode)) {
    ::close(fd);
    throw InputError(path.string() + ": is a directory, expected a file");
  }
  std::string data;
  if (st.st_size > 0) data.reserve(static_cast<std::size_t>(st.st_size));
  char buf[1 << 16];
  for (;;) {
    ssize_t got = ::read(fd, buf, sizeof buf);
    if (got < 0) {
      if (errno == EINTR) continue;
      std::string why = errno_text();
      ::close(fd);
      throw InputError(path.string() + ": cannot read (" + why + ")");
    }
    if (got == 0) break;
    data.append(buf, static_cast<std::size_t>(got));
  }
  ::close(fd);
  return data;
}

MappedFile::MappedFile(const std::filesystem::path& path) {
  int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw InputError(path.string() + ": cannot open (" + errno_text() + ")");
  struct stat st {};
  if (::fstat(fd, &st) == 0 && S_ISREG(st.st_mode) && st.st_size >= (1 << 20)) {
    void* p = ::mmap(nullptr, static_cast<std::size_t>(st.st_size), PROT_READ, MAP_PRIVATE | MAP_POPULATE, fd, 0);
    if (p != MAP_FAILED) {
      data_ = static_cast<const char*>(p);
      size_ = static_cast<std::size_t>(st.st_size);
      ::madvise(p, size_, MADV_SEQUENTIAL);
    }
  }
  ::close(fd);
  if (!data_) copy_ = read_file(path);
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
