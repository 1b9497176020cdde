#include "matfile.hpp"

#include <fcntl.h>
#include <matio.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <memory>
#include <mutex>

#include "errors.hpp"
#include "numbers.hpp"

namespace ilc::app {
namespace {

// libmatio reports through a process-wide log function; the default one prints to stderr. Ours
// keeps the last message so that it becomes part of the one-line error (libmatio is called from
// one thread at a time here).
std::string& last_matio_message() {
  static std::string message;
  return message;
}

void quiet_log(int /*level*/, char* message) { last_matio_message() = message ? message : ""; }

void install_log() {
  static std::once_flag once;
  std::call_once(once, [] { Mat_LogInitFunc("ilc", quiet_log); });
}

struct MatCloser {
  void operator()(mat_t* m) const { Mat_Close(m); }
};
struct VarFreer {
  void operator()(matvar_t* v) const { Mat_VarFree(v); }
};
using MatPtr = std::unique_ptr<mat_t, MatCloser>;
using VarPtr = std::unique_ptr<matvar_t, VarFreer>;

const char* class_name(matio_classes c) {
  switch (c) {
    case MAT_C_DOUBLE:
      return "double";
    case MAT_C_SINGLE:
      return "single";
    case MAT_C_INT8:
      return "int8";
    case MAT_C_UINT8:
      return "uint8";
    case MAT_C_INT16:
      return "int16";
    case MAT_C_UINT16:
      return "uint16";
    case MAT_C_INT32:
      return "int32";
    case MAT_C_UINT32:
      return "uint32";
    case MAT_C_INT64:
      return "int64";
    case MAT_C_UINT64:
      return "uint64";
    case MAT_C_CELL:
      return "cell";
    case MAT_C_STRUCT:
      return "struct";
    case MAT_C_CHAR:
      return "char";
    case MAT_C_SPARSE:
      return "sparse";
    case MAT_C_FUNCTION:
      return "function";
    case MAT_C_OBJECT:
      return "object";
    default:
      return "unknown";
  }
}

std::string dims_text(const matvar_t& v) {
  std::string s;
  for (int i = 0; i < v.rank; ++i) {
    if (i) s += 'x';
    s += std::to_string(v.dims[i]);
  }
  return s.empty() ? "empty" : s;
}

bool is_identifier(const std::string& s) {
  if (s.empty() || s.size() > 63 || !std::isalpha(static_cast<unsigned char>(s[0]))) return false;
  for (const char c : s)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_') return false;
  return true;
}

// The variable's samples as a real double array of `count` entries, or an InputError naming
// what it is instead.
VarPtr read_double(mat_t* mat, const std::string& source, const std::string& name,
                   std::size_t count, bool matrix, const std::string& expected) {
  VarPtr info(Mat_VarReadInfo(mat, name.c_str()));
  if (!info) return nullptr;
  const std::string what = "variable '" + escape_for_message(name) + "' is " +
                           (info->rank >= 0 && info->dims ? dims_text(*info) : "malformed") + " " +
                           (info->isComplex ? "complex " : "") +
                           (info->isLogical ? "logical" : class_name(info->class_type));
  std::size_t elements = info->rank > 0 && info->dims ? 1 : 0;
  for (int i = 0; i < info->rank && info->dims; ++i) elements *= info->dims[i];
  const bool shape_ok = info->rank == 2 && info->dims &&
                        (matrix ? info->dims[0] * info->dims[1] == count && info->dims[0] != 0 &&
                                      count / info->dims[0] == info->dims[1]
                                : (info->dims[0] == 1 || info->dims[1] == 1)) &&
                        elements == count;
  if (info->class_type != MAT_C_DOUBLE || info->isComplex || info->isLogical || !shape_ok)
    throw InputError(source + ": " + what + ", expected " + expected);
  VarPtr var(Mat_VarRead(mat, name.c_str()));
  if (!var || !var->data || var->data_type != MAT_T_DOUBLE || var->data_size != 8 ||
      var->nbytes != count * 8)
    throw InputError(source + ": variable '" + escape_for_message(name) + "' cannot be read (" +
                     escape_for_message(last_matio_message()) + "), expected " + expected);
  return var;
}

void copy_finite(const double* data, Eigen::Index n, Eigen::VectorXd& out,
                 const std::string& source, const std::string& label) {
  out.resize(n);
  for (Eigen::Index t = 0; t < n; ++t) {
    if (!std::isfinite(data[t]))
      throw InputError(source + ": " + label + "(" + std::to_string(t + 1) +
                       ") = " + format_number(data[t]) + " is not finite, expected finite numbers");
    out[t] = data[t];
  }
}

MatPtr open_mat(const std::filesystem::path& path, const std::string& source,
                const std::string& expected_file) {
  install_log();
  // libmatio reads by path and would block on a FIFO or read a device without end.
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0)
    throw InputError(source + ": cannot be opened (" + std::strerror(errno) + "), expected " +
                     expected_file);
  if (!S_ISREG(st.st_mode))
    throw InputError(source + ": not a regular file, expected " + expected_file);
  last_matio_message().clear();
  MatPtr mat(Mat_Open(path.c_str(), MAT_ACC_RDONLY));
  if (!mat)
    throw InputError(source + ": not a MAT-file (v4, v5 or v7.3) libmatio can read" +
                     (last_matio_message().empty()
                          ? std::string()
                          : " (" + escape_for_message(last_matio_message()) + ")") +
                     ", expected " + expected_file);

  return mat;
}

}  // namespace

std::vector<Eigen::VectorXd> read_mat(const std::filesystem::path& path,
                                      const std::vector<std::string>& axes, Eigen::Index n,
                                      bool all_required) {
  const std::string source = escape_for_message(path.string());
  const std::string expected_file = "a MAT-file with one double vector of " + std::to_string(n) +
                                    " samples per axis (" + join_for_message(axes) + ")";
  MatPtr mat = open_mat(path, source, expected_file);
  const std::size_t count = static_cast<std::size_t>(n);
  const std::string expected_vector =
      "a real double vector of " + std::to_string(n) + " samples (" + std::to_string(n) + "x1)";
  std::vector<Eigen::VectorXd> out(axes.size());
  bool any = false;
  for (std::size_t a = 0; a < axes.size(); ++a) {
    if (!is_identifier(axes[a])) continue;
    VarPtr var = read_double(mat.get(), source, axes[a], count, false, expected_vector);
    if (!var) continue;
    copy_finite(static_cast<const double*>(var->data), n, out[a], source, axes[a]);
    any = true;
  }
  if (any) {
    if (all_required)
      for (std::size_t a = 0; a < axes.size(); ++a)
        if (out[a].size() == 0)
          throw InputError(source + ": no variable '" + escape_for_message(axes[a]) +
                           "' for axis " + escape_for_message(axes[a]) + ", expected " +
                           expected_file);
    return out;
  }
  const std::string expected_matrix = "a real double " + std::to_string(n) + "x" +
                                      std::to_string(axes.size()) + " matrix (samples x the axes " +
                                      join_for_message(axes) + ")";
  VarPtr var =
      read_double(mat.get(), source, "signals", count * axes.size(), true, expected_matrix);
  if (!var)
    throw InputError(source + ": no variable named after an axis (" + join_for_message(axes) +
                     ") and no matrix 'signals', expected " + expected_file);
  if (var->dims[0] != count)
    throw InputError(source + ": variable 'signals' is " + dims_text(*var) + ", expected " +
                     expected_matrix);
  const double* data = static_cast<const double*>(var->data);  // column-major
  for (std::size_t a = 0; a < axes.size(); ++a)
    copy_finite(data + a * count, n, out[a], source, "signals(:, " + std::to_string(a + 1) + ")");
  return out;
}

NamedSignals read_mat_named(const std::filesystem::path& path) {
  const std::string source = escape_for_message(path.string());
  const std::string expected_file = "a MAT-file with one real double vector per axis";
  MatPtr mat = open_mat(path, source, expected_file);
  NamedSignals out;
  std::size_t length = 0;
  std::string first;
  while (VarPtr info{Mat_VarReadNextInfo(mat.get())}) {
    if (!info->name || info->class_type != MAT_C_DOUBLE || info->isComplex || info->isLogical ||
        info->rank != 2 || !info->dims || (info->dims[0] != 1 && info->dims[1] != 1))
      continue;
    const std::string name = info->name;
    const std::size_t samples = info->dims[0] * info->dims[1];
    if (name == "time" || samples < 2) continue;
    if (out.axes.empty()) {
      length = samples;
      first = name;
    } else if (samples != length) {
      throw InputError(source + ": variable '" + escape_for_message(name) + "' has " +
                       std::to_string(samples) + " samples, expected " + std::to_string(length) +
                       " as '" + escape_for_message(first) + "'");
    }
    out.axes.push_back(name);
  }
  if (out.axes.empty())
    throw InputError(source + ": no real double vector variable, expected " + expected_file);
  for (const std::string& name : out.axes) {
    VarPtr var = read_double(mat.get(), source, name, length, false,
                             "a real double vector of " + std::to_string(length) + " samples");
    out.columns.emplace_back();
    copy_finite(static_cast<const double*>(var->data), static_cast<Eigen::Index>(length),
                out.columns.back(), source, name);
  }
  return out;
}

std::string format_mat(const std::vector<std::string>& axes,
                       const std::vector<Eigen::VectorXd>& columns,
                       std::optional<double> sample_time) {
  return format_mat(axes, column_refs(columns), sample_time);
}

std::string format_mat(const std::vector<std::string>& axes, const ColumnRefs& columns,
                       std::optional<double> sample_time) {
  install_log();
  for (const auto& a : axes)
    if (!is_identifier(a) || a == "time")
      throw InputError("axis name '" + escape_for_message(a) +
                       "' cannot be a MAT-file variable name, expected a letter followed by "
                       "letters, digits or '_' (at most 63)");
  // libmatio writes by path: an anonymous memory file, whose bytes are then written atomically
  // like every other output.
  const int fd = ::memfd_create("ilc-mat", MFD_CLOEXEC);
  if (fd < 0) throw Failure(std::string("memfd_create failed: ") + std::strerror(errno));
  struct FdCloser {
    int fd;
    ~FdCloser() { ::close(fd); }
  } closer{fd};
  const std::string name = "/proc/self/fd/" + std::to_string(fd);
  const auto fail = [&](const std::string& what) {
    return Failure("writing a MAT-file: " + what + " (" + last_matio_message() + ")");
  };
  {
    MatPtr mat(Mat_CreateVer(name.c_str(), nullptr, MAT_FT_MAT5));
    if (!mat) throw fail("cannot create it");
    const Eigen::Index n = columns.empty() ? 0 : columns.front()->size();
    const auto write = [&](const std::string& var_name, const double* data) {
      std::size_t dims[2] = {static_cast<std::size_t>(n), 1};
      VarPtr var(Mat_VarCreate(var_name.c_str(), MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims,
                               const_cast<double*>(data), MAT_F_DONT_COPY_DATA));
      if (!var || Mat_VarWrite(mat.get(), var.get(), MAT_COMPRESSION_NONE) != 0)
        throw fail("cannot write variable " + var_name);
    };
    if (sample_time) {
      Eigen::VectorXd t(n);
      for (Eigen::Index i = 0; i < n; ++i) t[i] = static_cast<double>(i) * *sample_time;
      write("time", t.data());
    }
    for (std::size_t a = 0; a < axes.size(); ++a) write(axes[a], columns[a]->data());
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0) throw Failure(std::string("fstat failed: ") + std::strerror(errno));
  std::string bytes(static_cast<std::size_t>(st.st_size), '\0');
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t r =
        ::pread(fd, bytes.data() + done, bytes.size() - done, static_cast<off_t>(done));
    if (r <= 0)
      throw Failure(std::string("reading back the MAT-file failed: ") + std::strerror(errno));
    done += static_cast<std::size_t>(r);
  }
  return bytes;
}

}  // namespace ilc::app
