#pragma once
// What the fuzz targets share. File readers take a path, so each input is written to a temp file
// of this process (its name carries the process id: libFuzzer's -jobs and -fork run several),
// removed when the process exits. Bad input is expected to be refused by the reader's documented
// error (data::DataError, a std::invalid_argument); any other exception escaping is a finding and
// aborts the run, like a crash.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string>
#include <type_traits>

#ifdef LAPFOV_FUZZ_H5_OBJECTS
#include "h5_objects.hpp"
#endif

namespace lapfov::fuzz {

/// Runs a byte decoder, `decode(data, size, out)` returning a status enum with kOk; the status
/// must have a printable name (to_string). True when the decoder accepted the bytes.
template <class Decode, class Out>
bool accepted(Decode decode, const std::uint8_t* data, std::size_t size, Out& out) {
  using Status = std::decay_t<decltype(decode(data, size, out))>;
  const Status st = decode(data, size, out);
  (void)to_string(st);
  return st == Status::kOk;
}

class InputFile {
 public:
  /// `name`: the file name after the per-process prefix, extension included ("seq.h5").
  explicit InputFile(const std::string& name)
      : path_((std::filesystem::temp_directory_path() /
               ("lapfov_fuzz_" + std::to_string(::getpid()) + "_" + name))
                  .string()) {}
  ~InputFile() {
    std::error_code ec;
    std::filesystem::remove(path_, ec);
  }
  InputFile(const InputFile&) = delete;
  InputFile& operator=(const InputFile&) = delete;

  /// Replaces the file's contents with the input; returns its path.
  const std::string& write(const std::uint8_t* data, std::size_t size) const {
    std::ofstream out(path_, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
    out.close();
    if (!out) {
      std::fprintf(stderr, "fuzz: cannot write %s\n", path_.c_str());
      std::abort();
    }
    return path_;
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

/// The file an HDF5 reader's target opens: the input's bytes as they are, or, in a
/// `*_h5_objects` target (LAPFOV_FUZZ_H5_OBJECTS), the objects they describe written by libhdf5
/// (h5_objects.hpp).
inline const std::string& write_h5_input(const InputFile& file, const std::uint8_t* data,
                                         std::size_t size) {
#ifdef LAPFOV_FUZZ_H5_OBJECTS
  h5obj::write_file(data, size, file.path());
  return file.path();
#else
  return file.write(data, size);
#endif
}

/// Reports an exception other than the reader's documented one and aborts (a finding).
[[noreturn]] inline void unexpected_exception(const std::exception& e) {
  std::fprintf(stderr, "fuzz: unexpected exception: %s\n", e.what());
  std::abort();
}

/// A property that must hold for every input the reader accepted.
inline void require(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "fuzz: property violated: %s\n", what);
    std::abort();
  }
}

}  // namespace lapfov::fuzz
