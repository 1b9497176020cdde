// Whole-file reading and crash-safe (atomic) file writing.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace ilc::app {

/// The contents of a file. Throws InputError when it cannot be opened (missing, a directory).
std::string read_file(const std::filesystem::path& path);

/// A file mapped read-only into memory (the whole of it, prefaulted): parsing a large signal
/// file this way avoids copying it. Throws InputError like read_file.
class MappedFile {
 public:
  explicit MappedFile(const std::filesystem::path& path);
  ~MappedFile();
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;
  std::string_view text() const { return data_ ? std::string_view(data_, size_) : std::string_view(copy_); }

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
