#include "lapfov/perception/checkpoint.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <set>

#include <ATen/CPUGeneratorImpl.h>
#include <torch/torch.h>
#include <nlohmann/json.hpp>

namespace lapfov::perception {
namespace fs = std::filesystem;
using nlohmann::json;

CheckpointMismatch::CheckpointMismatch(const std::string& what, std::string field)
    : std::invalid_argument(what), field_(std::move(field)) {}

namespace {

constexpr int kFormat = 1;

// fsync of a file or a folder (a rename is durable once its folder is synced).
void sync_path(const fs::path& p, bool directory) {
  const int fd = ::open(p.c_str(), directory ? (O_RDONLY | O_DIRECTORY) : O_RDONLY);
  if (fd < 0)
    throw std::runtime_error(p.string() + ": cannot open for fsync: " + std::strerror(errno));
  const int rc = ::fsync(fd);
  ::close(fd);
  if (rc != 0) throw std::runtime_error(p.string() + ": fsync failed: " + std::strerror(errno));
}

fs::path parent_of(const fs::path& p) {
  return p.has_parent_path() ? p.parent_path() : fs::path(".");
}

// Renames a complete, synced `tmp` over `path` and syncs the folder.
void commit(const fs::path& tmp, const fs::path& path) {
  fs::rename(tmp, path);
  sync_path(parent_of(path), true);
}

template <class T>
void write_archive(const T& object, const fs::path& path) {
  torch::serialize::OutputArchive archive;
  object.save(archive);
  archive.save_to(path.string());
  sync_path(path, false);
}

torch::Device device_of(const torch::nn::Module& m) {
  for (const auto& p : m.parameters()) return p.device();
  for (const auto& b : m.buffers()) return b.device();
  return torch::kCPU;
}

torch::Device device_of(const torch::optim::Optimizer& o) {
  for (const auto& g : o.param_groups())
    for (const auto& p : g.params()) return p.device();
  return torch::kCPU;
}

std::string generation_name(long g) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%06ld", g);
  return buf;
}

bool is_generation(const fs::directory_entry& e) {
  const std::string n = e.path().filename().string();
  return e.is_directory() && !n.empty() &&
         std::all_of(n.begin(), n.end(), [](char c) { return c >= '0' && c <= '9'; });
}

void check_names(const std::vector<CheckpointModule>& modules) {
  std::set<std::string> seen;
  for (const auto& m : modules) {
    const bool ok = !m.name.empty() && std::all_of(m.name.begin(), m.name.end(), [](char c) {
      return std::isalnum(static_cast<unsigned char>(c)) || c == '_';
    });
    if (!ok || m.name == "optim" || m.name == "rng" || !seen.insert(m.name).second)
      throw std::invalid_argument("checkpoint: bad or repeated module name '" + m.name + "'");
    if (!m.module) throw std::invalid_argument("checkpoint: module '" + m.name + "' is null");
  }
}

struct Difference {
  std::string path;
  const json* a = nullptr;  // nullptr: absent
  const json* b = nullptr;
};

bool find_difference(const json& a, const json& b, const std::string& path, Difference& d) {
  auto child = [&](const std::string& key) { return path.empty() ? key : path + "." + key; };
  if (a.is_object() && b.is_object()) {
    for (auto it = a.begin(); it != a.end(); ++it) {
      if (!b.contains(it.key())) {
        d = {child(it.key()), &it.value(), nullptr};
        return true;
      }
      if (find_difference(it.value(), b.at(it.key()), child(it.key()), d)) return true;
    }
    for (auto it = b.begin(); it != b.end(); ++it)
      if (!a.contains(it.key())) {
        d = {child(it.key()), nullptr, &it.value()};
        return true;
      }
    return false;
  }
  if (a.is_array() && b.is_array() && a.size() == b.size()) {
    for (size_t i = 0; i < a.size(); ++i)
      if (find_difference(a[i], b[i], path + "[" + std::to_string(i) + "]", d)) return true;
    return false;
  }
  if (a == b) return false;
  d = {path.empty() ? "(root)" : path, &a, &b};
  return true;
}

std::string shown(const json* v) {
  if (!v) return "absent";
  std::string s = v->dump();
  return s.size() > 80 ? s.substr(0, 77) + "..." : s;
}

at::Tensor cpu_generator_state() {
  at::Generator gen = at::detail::getDefaultCPUGenerator();
  std::lock_guard<std::mutex> lock(gen.mutex());
  return gen.get_state();
}

void set_cpu_generator_state(const at::Tensor& state) {
  at::Generator gen = at::detail::getDefaultCPUGenerator();
  std::lock_guard<std::mutex> lock(gen.mutex());
  gen.set_state(state);
}

}  // namespace

std::string first_difference(const json& a, const json& b) {
  Difference d;
  return find_difference(a, b, "", d) ? d.path : std::string();
}

void write_file_atomic(const std::string& path, const std::string& text) {
  const fs::path tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error(tmp.string() + ": cannot write");
    out << text;
    out.flush();
    if (!out) throw std::runtime_error(tmp.string() + ": write failed");
  }
  sync_path(tmp, false);
  commit(tmp, path);
}

void save_module_atomic(const torch::nn::Module& module, const std::string& path) {
  const fs::path tmp = path + ".tmp";
  write_archive(module, tmp);
  commit(tmp, path);
}

void load_module(torch::nn::Module& module, const std::string& path) {
  torch::serialize::InputArchive archive;
  archive.load_from(path, device_of(module));
  module.load(archive);
}

Checkpoint::Checkpoint(std::string dir) : dir_(std::move(dir)) {}

bool Checkpoint::exists() const {
  return fs::exists(fs::path(dir_) / "state.json");
}

void Checkpoint::save(const json& config, const json& state,
                      const std::vector<CheckpointModule>& modules,
                      const torch::optim::Optimizer& optim) const {
  check_names(modules);
  const fs::path dir(dir_);
  fs::create_directories(dir);
  // Above every generation on disk, committed or left by an interrupted save.
  long gen = 0;
  for (const auto& e : fs::directory_iterator(dir))
    if (is_generation(e)) gen = std::max(gen, std::stol(e.path().filename().string()));
  ++gen;
  const fs::path g = dir / generation_name(gen);
  fs::create_directory(g);
  for (const auto& m : modules) write_archive(*m.module, g / (m.name + ".pt"));
  write_archive(optim, g / "optim.pt");
  {
    torch::serialize::OutputArchive archive;
    archive.write("cpu", cpu_generator_state());
    archive.save_to((g / "rng.pt").string());
    sync_path(g / "rng.pt", false);
  }
  sync_path(g, true);
  sync_path(dir, true);
  const json doc = {{"format", kFormat}, {"generation", gen}, {"config", config}, {"state", state}};
  write_file_atomic((dir / "state.json").string(), doc.dump(1));
  // Committed: the older generations and the leftovers of interrupted saves can go.
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir))
    if (is_generation(e) && e.path() != g) fs::remove_all(e.path(), ec);
}

json Checkpoint::load(const json& config, const std::vector<CheckpointModule>& modules,
                      torch::optim::Optimizer& optim) const {
  check_names(modules);
  const fs::path dir(dir_), state_path = dir / "state.json";
  std::ifstream in(state_path);
  if (!in) throw std::runtime_error(state_path.string() + ": cannot read");
  json doc;
  try {
    doc = json::parse(in);
  } catch (const json::exception& e) {
    throw std::runtime_error(state_path.string() + ": unreadable checkpoint state (" + e.what() +
                             ")");
  }
  if (!doc.is_object() || doc.value("format", 0) != kFormat || !doc.contains("generation") ||
      !doc.contains("config") || !doc.contains("state"))
    throw std::runtime_error(dir_ + ": not a checkpoint of format " + std::to_string(kFormat) +
                             "; start over with --no-resume, or use another --out");
  Difference d;
  if (find_difference(doc.at("config"), config, "", d))
    throw CheckpointMismatch(dir_ + " holds a checkpoint of a different configuration: '" + d.path +
                                 "' is " + shown(d.a) + " there and " + shown(d.b) +
                                 " now; use the original settings, another --out, or "
                                 "--no-resume to start over",
                             d.path);
  const fs::path g = dir / generation_name(doc.at("generation").get<long>());
  for (const auto& m : modules) load_module(*m.module, (g / (m.name + ".pt")).string());
  {
    torch::serialize::InputArchive archive;
    archive.load_from((g / "optim.pt").string(), device_of(optim));
    optim.load(archive);
  }
  {
    torch::serialize::InputArchive archive;
    archive.load_from((g / "rng.pt").string());
    at::Tensor s;
    archive.read("cpu", s);
    set_cpu_generator_state(s);
  }
  return doc.at("state");
}

void Checkpoint::remove() const {
  fs::remove_all(dir_);
}

}  // namespace lapfov::perception
