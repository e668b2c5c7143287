#include "lapfov/perception/model_card.hpp"

#include <array>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "lapfov/data/errors.hpp"

namespace lapfov::perception {
namespace {

// SHA-256 per FIPS 180-4, streaming over 64-byte blocks.
class Sha256 {
 public:
  void update(const unsigned char* data, size_t n) {
    for (size_t i = 0; i < n; ++i) {
      block_[fill_++] = data[i];
      if (fill_ == 64) {
        compress();
        fill_ = 0;
      }
    }
    bits_ += 8ull * n;
  }
  std::string hex() {
    const std::uint64_t bits = bits_;
    const unsigned char pad80 = 0x80, zero = 0;
    update(&pad80, 1);
    while (fill_ != 56) update(&zero, 1);
    for (int i = 7; i >= 0; --i) {
      const unsigned char b = static_cast<unsigned char>(bits >> (8 * i));
      update(&b, 1);
    }
    std::string out;
    char buf[9];
    for (std::uint32_t v : h_) {
      std::snprintf(buf, sizeof buf, "%08x", v);
      out += buf;
    }
    return out;
  }

 private:
  static std::uint32_t rotr(std::uint32_t x, int n) { return (x >> n) | (x << (32 - n)); }
  void compress() {
    static constexpr std::uint32_t k[64] = {
        0x428a2f98, 0x71374491, 0xb5c0fbcf, 0xe9b5dba5, 0x3956c25b, 0x59f111f1, 0x923f82a4,
        0xab1c5ed5, 0xd807aa98, 0x12835b01, 0x243185be, 0x550c7dc3, 0x72be5d74, 0x80deb1fe,
        0x9bdc06a7, 0xc19bf174, 0xe49b69c1, 0xefbe4786, 0x0fc19dc6, 0x240ca1cc, 0x2de92c6f,
        0x4a7484aa, 0x5cb0a9dc, 0x76f988da, 0x983e5152, 0xa831c66d, 0xb00327c8, 0xbf597fc7,
        0xc6e00bf3, 0xd5a79147, 0x06ca6351, 0x14292967, 0x27b70a85, 0x2e1b2138, 0x4d2c6dfc,
        0x53380d13, 0x650a7354, 0x766a0abb, 0x81c2c92e, 0x92722c85, 0xa2bfe8a1, 0xa81a664b,
        0xc24b8b70, 0xc76c51a3, 0xd192e819, 0xd6990624, 0xf40e3585, 0x106aa070, 0x19a4c116,
        0x1e376c08, 0x2748774c, 0x34b0bcb5, 0x391c0cb3, 0x4ed8aa4a, 0x5b9cca4f, 0x682e6ff3,
        0x748f82ee, 0x78a5636f, 0x84c87814, 0x8cc70208, 0x90befffa, 0xa4506ceb, 0xbef9a3f7,
        0xc67178f2};
    std::uint32_t w[64];
    for (int i = 0; i < 16; ++i)
      w[i] = (std::uint32_t(block_[4 * i]) << 24) | (std::uint32_t(block_[4 * i + 1]) << 16) |
             (std::uint32_t(block_[4 * i + 2]) << 8) | std::uint32_t(block_[4 * i + 3]);
    for (int i = 16; i < 64; ++i) {
      const std::uint32_t s0 = rotr(w[i - 15], 7) ^ rotr(w[i - 15], 18) ^ (w[i - 15] >> 3);
      const std::uint32_t s1 = rotr(w[i - 2], 17) ^ rotr(w[i - 2], 19) ^ (w[i - 2] >> 10);
      w[i] = w[i - 16] + s0 + w[i - 7] + s1;
    }
    std::uint32_t a = h_[0], b = h_[1], c = h_[2], d = h_[3], e = h_[4], f = h_[5], g = h_[6],
                  h = h_[7];
    for (int i = 0; i < 64; ++i) {
      const std::uint32_t S1 = rotr(e, 6) ^ rotr(e, 11) ^ rotr(e, 25);
      const std::uint32_t ch = (e & f) ^ (~e & g);
      const std::uint32_t t1 = h + S1 + ch + k[i] + w[i];
      const std::uint32_t S0 = rotr(a, 2) ^ rotr(a, 13) ^ rotr(a, 22);
      const std::uint32_t maj = (a & b) ^ (a & c) ^ (b & c);
      const std::uint32_t t2 = S0 + maj;
      h = g;
      g = f;
      f = e;
      e = d + t1;
      d = c;
      c = b;
      b = a;
      a = t1 + t2;
    }
    h_[0] += a;
    h_[1] += b;
    h_[2] += c;
    h_[3] += d;
    h_[4] += e;
    h_[5] += f;
    h_[6] += g;
    h_[7] += h;
  }

  std::array<std::uint32_t, 8> h_ = {0x6a09e667, 0xbb67ae85, 0x3c6ef372, 0xa54ff53a,
                                     0x510e527f, 0x9b05688c, 0x1f83d9ab, 0x5be0cd19};
  std::array<unsigned char, 64> block_{};
  size_t fill_ = 0;
  std::uint64_t bits_ = 0;
};

}  // namespace

std::string card_path_for(const std::string& model_path) {
  std::filesystem::path p(model_path);
  p.replace_extension(".json");
  return p.string();
}

std::string sha256_bytes(const std::string& bytes) {
  Sha256 s;
  s.update(reinterpret_cast<const unsigned char*>(bytes.data()), bytes.size());
  return s.hex();
}

std::string sha256_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open for hashing");
  Sha256 s;
  std::array<char, 1 << 16> buf;
  while (in) {
    in.read(buf.data(), buf.size());
    s.update(reinterpret_cast<const unsigned char*>(buf.data()), static_cast<size_t>(in.gcount()));
  }
  return s.hex();
}

void write_model_card(const std::string& model_path, ModelCard card) {
  card.sha256 = sha256_file(model_path);
  nlohmann::json j = nlohmann::json::parse(card.extra_json.empty() ? "{}" : card.extra_json);
  if (!j.is_object()) throw std::invalid_argument("write_model_card: extra_json is not an object");
  j["format"] = kModelCardFormat;
  j["model_file"] = std::filesystem::path(model_path).filename().string();
  j["kind"] = card.kind;
  j["architecture"] = card.architecture;
  j["input_height"] = card.input_height;
  j["input_width"] = card.input_width;
  if (card.dmin_m > 0 || card.dmax_m > 0) {
    j["dmin_m"] = card.dmin_m;
    j["dmax_m"] = card.dmax_m;
  }
  j["sha256"] = card.sha256;
  const std::string path = card_path_for(model_path);
  std::ofstream out(path);
  if (!out) throw std::runtime_error(path + ": cannot write model card");
  out << j.dump(2) << "\n";
}

ModelCard read_model_card(const std::string& model_path) {
  const std::string path = card_path_for(model_path);
  std::error_code ec;
  if (!std::filesystem::is_regular_file(model_path, ec))
    throw data::DataError(model_path + ": no such model file");
  std::ifstream in(path);
  if (!in)
    throw data::DataError(path + ": model card missing (expected beside " + model_path + ")");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const std::exception& e) {
    throw data::DataError(path + ": malformed model card: " + e.what());
  }
  ModelCard c;
  try {
    c.kind = j.at("kind").get<std::string>();
    c.architecture = j.value("architecture", std::string());
    c.input_height = j.at("input_height").get<int>();
    c.input_width = j.at("input_width").get<int>();
    c.dmin_m = j.value("dmin_m", 0.0);
    c.dmax_m = j.value("dmax_m", 0.0);
    c.sha256 = j.at("sha256").get<std::string>();
  } catch (const std::exception& e) {
    throw data::DataError(path + ": model card field: " + e.what());
  }
  c.extra_json = j.dump();
  return c;
}

ModelCard read_verified_card(const std::string& model_path) {
  ModelCard c = read_model_card(model_path);
  const std::string actual = sha256_file(model_path);
  if (actual != c.sha256)
    throw data::DataError(model_path + ": sha256 " + actual + " does not match its card (" +
                          card_path_for(model_path) + ": " + c.sha256 + ")");
  return c;
}

std::string card_field(const ModelCard& card, const std::string& path,
                       const std::string& fallback) {
  nlohmann::json j = nlohmann::json::parse(card.extra_json.empty() ? "{}" : card.extra_json);
  const nlohmann::json* cur = &j;
  std::stringstream ss(path);
  std::string key;
  while (std::getline(ss, key, '/')) {
    if (!cur->is_object() || !cur->contains(key)) return fallback;
    cur = &(*cur)[key];
  }
  return cur->dump();
}

}  // namespace lapfov::perception
