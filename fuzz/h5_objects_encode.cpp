// Writes HDF5 files in the input form of the `*_h5_objects` fuzz targets (h5_objects.hpp), for
// their seed corpora (fuzz/make_seeds.sh), and checks that form's round trip.
//   h5_objects_encode IN.h5 OUT.bin          encode one file
//   h5_objects_encode --decode IN.bin OUT.h5 write the file an input describes (a finding's)
//   h5_objects_encode --round-trip IN.h5...  encode, write the objects back with libhdf5, encode
//                                            again: the same bytes, and nothing skipped
//   h5_objects_encode --current IN.h5 SEED.bin...  each SEED.bin is IN.h5's encoding now (a
//                                            committed seed that no longer is: rerun
//                                            fuzz/make_seeds.sh)
// Exit 0, or 2 for a file that cannot be read, 1 for a round trip that differs.
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "h5_objects.hpp"

namespace {
namespace h5obj = lapfov::fuzz::h5obj;

bool encode(const std::string& path, std::vector<std::uint8_t>* out, int* skipped) {
  if (h5obj::encode_file(path, out, skipped)) return true;
  std::fprintf(stderr, "h5_objects_encode: %s: cannot read as HDF5\n", path.c_str());
  return false;
}

std::vector<char> read_bytes(const std::string& path, bool* ok) {
  std::ifstream in(path, std::ios::binary);
  *ok = static_cast<bool>(in);
  return {(std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>()};
}

int current(int argc, char** argv) {
  if (argc < 4 || argc % 2 != 0) return 2;
  int status = 0;
  for (int i = 2; i + 1 < argc; i += 2) {
    std::vector<std::uint8_t> now;
    int skipped = 0;
    bool ok = false;
    const std::vector<char> seed = read_bytes(argv[i + 1], &ok);
    if (!ok) {
      std::fprintf(stderr, "h5_objects_encode: cannot read %s\n", argv[i + 1]);
      return 2;
    }
    if (!encode(argv[i], &now, &skipped)) return 2;
    const bool same = now.size() == seed.size() &&
                      std::equal(now.begin(), now.end(), seed.begin(), [](std::uint8_t a, char b) {
                        return a == static_cast<std::uint8_t>(b);
                      });
    std::printf("%s: %s\n", argv[i + 1], same ? "current" : "STALE (rerun fuzz/make_seeds.sh)");
    if (!same) status = 1;
  }
  return status;
}

int round_trip(int argc, char** argv) {
  const std::string tmp = (std::filesystem::temp_directory_path() /
                           ("h5_objects_round_trip_" + std::to_string(::getpid()) + ".h5"))
                              .string();
  int status = 0;
  for (int i = 2; i < argc; ++i) {
    std::vector<std::uint8_t> a, b;
    int skipped_a = 0, skipped_b = 0;
    if (!encode(argv[i], &a, &skipped_a)) return 2;
    h5obj::write_file(a.data(), a.size(), tmp);
    if (!encode(tmp, &b, &skipped_b)) return 2;
    const bool same = a == b && skipped_a == 0 && skipped_b == 0;
    std::printf("%s: %zu bytes, %d skipped, round trip %s\n", argv[i], a.size(), skipped_a,
                same ? "equal" : "DIFFERS");
    if (!same) status = 1;
  }
  std::filesystem::remove(tmp);
  return argc > 2 ? status : 2;
}
}  // namespace

int main(int argc, char** argv) {
  if (argc >= 2 && std::string(argv[1]) == "--round-trip") return round_trip(argc, argv);
  if (argc >= 2 && std::string(argv[1]) == "--current") return current(argc, argv);
  if (argc == 4 && std::string(argv[1]) == "--decode") {
    bool ok = false;
    const std::vector<char> bytes = read_bytes(argv[2], &ok);
    if (!ok) {
      std::fprintf(stderr, "h5_objects_encode: cannot read %s\n", argv[2]);
      return 2;
    }
    h5obj::write_file(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size(), argv[3]);
    std::printf("%s: written from %zu bytes\n", argv[3], bytes.size());
    return 0;
  }
  if (argc != 3) {
    std::fprintf(stderr,
                 "usage: h5_objects_encode IN.h5 OUT.bin | --decode IN.bin OUT.h5 | --round-trip "
                 "IN.h5... | --current IN.h5 SEED.bin...\n");
    return 2;
  }
  std::vector<std::uint8_t> bytes;
  int skipped = 0;
  if (!encode(argv[1], &bytes, &skipped)) return 2;
  std::ofstream out(argv[2], std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
  if (!out) {
    std::fprintf(stderr, "h5_objects_encode: cannot write %s\n", argv[2]);
    return 2;
  }
  std::printf("%s: %zu bytes (%d objects or attributes skipped)\n", argv[2], bytes.size(), skipped);
  return 0;
}
