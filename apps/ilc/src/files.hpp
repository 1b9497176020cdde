// Whole-file reading and crash-safe (atomic) file writing.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace ilc::app {

/// The default bound of read_file: no job or signal file of a sane size comes near it.
inline constexpr std::size_t default_max_file_bytes = std::size_t{64} << 20;

/// The contents of a file, at most max_bytes of them: a larger file (or a device or FIFO that
/// delivers more) throws InputError "<path>: larger than <max_bytes> bytes, expected ...", as
/// does a file that cannot be opened (missing, a directory). `what` names the expected contents
/// in that message ("a job file").
std::string read_file(const std::filesystem::path& path,
                      std::size_t max_bytes = default_max_file_bytes,
                      const std::string& what = "a text file of at most 64 MiB");

/// s fit for a one-line message: printable ASCII and UTF-8 kept, control bytes, NUL, DEL and
/// backslashes written as \xNN (\t, \r, \n, \\ for the common ones).
std::string escaped(std::string_view s);

/// A file read for parsing, at most max_bytes: a large regular file is mapped read-only into
/// memory (the whole of it, prefaulted), which avoids copying it; anything else (a small file,
/// a device, a FIFO, a pipe) is read with the bound, and never mapped. Throws InputError like
/// read_file.
class MappedFile {
 public:
  explicit MappedFile(const std::filesystem::path& path,
                      std::size_t max_bytes = default_max_file_bytes,
                      const std::string& what = "a text file of at most 64 MiB");
  ~MappedFile();
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;
  std::string_view text() const {
    return data_ ? std::string_view(data_, size_) : std::string_view(copy_);
  }

 private:
  const char* data_ = nullptr;
  std::size_t size_ = 0;
  std::string copy_;  // small or unmappable files
};

/// Writes contents to path atomically: a temporary file in the same directory is written,
/// fsync'ed and renamed over path, then the directory is fsync'ed. A reader (or a crash) sees
/// the old file or the complete new one, never a part. Throws Failure on I/O errors.
void write_file_atomic(const std::filesystem::path& path, std::string_view contents);
/// The same for contents given in pieces (written in order).
void write_file_atomic(const std::filesystem::path& path, const std::vector<std::string_view>& parts);

/// Fault injection for the crash tests: when the environment variable ILC_FAULT names this
/// point, the process kills itself with SIGKILL here. Points: "before-commit" (store written,
/// transaction open), "after-commit" (trial recorded, output not yet written), "before-rename"
/// (output complete in its temporary file).
void fault_point(const char* name);

/// fsync of a directory, so that a rename or a new entry in it survives a power loss.
void sync_directory(const std::filesystem::path& dir);

}  // namespace ilc::app
