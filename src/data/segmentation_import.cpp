#include "lapfov/data/segmentation_import.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "lapfov/core/enum_names.hpp"
#include "lapfov/data/frame_source.hpp"  // open_video
#include "lapfov/data/pose_import.hpp"   // list_images
#include "lapfov/data/xml.hpp"

namespace lapfov::data {
namespace fs = std::filesystem;
using nlohmann::json;

AnnotationFormat parse_annotation_format(const std::string& s) {
  return core::enum_parse<AnnotationFormat>(s, kAnnotationFormatNames, "--format");
}

const char* to_string(AnnotationFormat f) noexcept {
  return core::enum_name(f, kAnnotationFormatNames);
}

// ============================================================================ building blocks
void fill_polygon(cv::Mat& mask, const std::vector<cv::Point2d>& polygon, PixelConvention conv,
                  const std::string& what) {
  CV_Assert(mask.type() == CV_8UC1);
  if (polygon.size() < 3)
    throw DataError(what + ": polygon has " + std::to_string(polygon.size()) +
                    " vertices (3 or more needed)");
  const bool corner = conv == PixelConvention::kCornerOrigin;
  // Pixel x's centre sits at x + offset in the polygon's coordinates.
  const double offset = corner ? 0.5 : 0.0;
  const double lo = corner ? 0.0 : -0.5;
  const double eps = 1e-6;
  for (const auto& p : polygon) {
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || p.x < lo - eps || p.y < lo - eps ||
        p.x > mask.cols + lo + eps || p.y > mask.rows + lo + eps) {
      std::ostringstream os;
      os << what << ": polygon vertex (" << p.x << ", " << p.y << ") outside the " << mask.cols
         << "x" << mask.rows << " image";
      throw DataError(os.str());
    }
  }
  // Scanline fill, even-odd rule, sampled at pixel centres; an edge counts for the rows whose
  // centre lies in its half-open y range, so shared vertices are counted once.
  std::vector<double> xs;
  const size_t n = polygon.size();
  for (int y = 0; y < mask.rows; ++y) {
    const double yc = y + offset;
    xs.clear();
    for (size_t i = 0; i < n; ++i) {
      const cv::Point2d& a = polygon[i];
      const cv::Point2d& b = polygon[(i + 1) % n];
      if ((a.y <= yc) != (b.y <= yc)) xs.push_back(a.x + (yc - a.y) * (b.x - a.x) / (b.y - a.y));
    }
    std::sort(xs.begin(), xs.end());
    uchar* row = mask.ptr<uchar>(y);
    for (size_t k = 0; k + 1 < xs.size(); k += 2) {
      // Centres in [xa, xb): corner origin; [xa, xb]: centre origin (outline included).
      const int from = std::max(0, static_cast<int>(std::ceil(xs[k] - offset - eps)));
      const int to =
          std::min(mask.cols - 1, corner ? static_cast<int>(std::ceil(xs[k + 1] - offset - eps)) - 1
                                         : static_cast<int>(std::floor(xs[k + 1] - offset + eps)));
      for (int x = from; x <= to; ++x) row[x] = 1;
    }
  }
  if (!corner) {
    // The outline itself, as LabelMe's export (PIL ImageDraw.polygon with an outline) draws it.
    for (size_t i = 0; i < n; ++i) {
      const cv::Point a(cvRound(polygon[i].x), cvRound(polygon[i].y));
      const cv::Point b(cvRound(polygon[(i + 1) % n].x), cvRound(polygon[(i + 1) % n].y));
      cv::line(mask, a, b, cv::Scalar(1), 1, cv::LINE_8);
    }
  }
}

std::vector<std::uint32_t> coco_rle_decode_string(const std::string& s, const std::string& what) {
  // pycocotools rleFrString: each count is a little-endian base-32 varint, 5 bits per character
  // (char - 48), bit 0x20 = more characters follow, bit 0x10 of the last one = negative; from the
  // fourth count on, the value is a difference to the count two places earlier.
  std::vector<std::uint32_t> counts;
  size_t p = 0;
  while (p < s.size()) {
    long long x = 0;
    int k = 0;
    bool more = true;
    while (more) {
      if (p >= s.size()) throw DataError(what + ": compressed RLE string ends inside a count");
      const int c = static_cast<unsigned char>(s[p]) - 48;
      if (c < 0 || c > 63)
        throw DataError(what + ": compressed RLE string has a character outside '0'..'o'");
      if (k >= 12) throw DataError(what + ": compressed RLE count too long");
      x |= static_cast<long long>(c & 0x1f) << (5 * k);
      more = (c & 0x20) != 0;
      ++p;
      ++k;
      if (!more && (c & 0x10)) x |= -(1LL << (5 * k));  // sign-extend
    }
    if (counts.size() > 2) x += counts[counts.size() - 2];
    if (x < 0 || x > 0xffffffffLL)
      throw DataError(what + ": compressed RLE decodes to a negative run (count " +
                      std::to_string(counts.size()) + ")");
    counts.push_back(static_cast<std::uint32_t>(x));
  }
  return counts;
}

std::string coco_rle_encode_string(const std::vector<std::uint32_t>& counts) {
  std::string s;
  for (size_t i = 0; i < counts.size(); ++i) {
    long long x = counts[i];
    if (i > 2) x -= counts[i - 2];
    bool more = true;
    while (more) {
      int c = static_cast<int>(x & 0x1f);
      x >>= 5;  // arithmetic shift: negative values keep their sign
      more = (c & 0x10) ? x != -1 : x != 0;
      if (more) c |= 0x20;
      s += static_cast<char>(c + 48);
    }
  }
  return s;
}

cv::Mat coco_rle_to_mask(const std::vector<std::uint32_t>& counts, int height, int width,
                         const std::string& what) {
  const std::uint64_t total =
      static_cast<std::uint64_t>(height) * static_cast<std::uint64_t>(width);
  std::uint64_t sum = 0;
  for (std::uint32_t c : counts) sum += c;
  if (sum != total)
    throw DataError(what + ": RLE counts sum to " + std::to_string(sum) +
                    ", not h*w = " + std::to_string(height) + "*" + std::to_string(width) + " = " +
                    std::to_string(total));
  cv::Mat mask = cv::Mat::zeros(height, width, CV_8UC1);
  std::uint64_t idx = 0;
  for (size_t i = 0; i < counts.size(); ++i) {
    if (i % 2 == 1) {
      for (std::uint64_t j = idx; j < idx + counts[i]; ++j)
        mask.at<uchar>(static_cast<int>(j % height), static_cast<int>(j / height)) = 1;
    }
    idx += counts[i];
  }
  return mask;
}

std::vector<std::uint32_t> coco_rle_from_mask(const cv::Mat& mask01) {
  CV_Assert(mask01.type() == CV_8UC1);
  std::vector<std::uint32_t> counts;
  uchar cur = 0;
  std::uint32_t run = 0;
  for (int x = 0; x < mask01.cols; ++x)
    for (int y = 0; y < mask01.rows; ++y) {
      const uchar v = mask01.at<uchar>(y, x) ? 1 : 0;
      if (v != cur) {
        counts.push_back(run);
        run = 0;
        cur = v;
      }
      ++run;
    }
  counts.push_back(run);
  return counts;
}

// ============================================================================ helpers
namespace {

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

bool iequal(const std::string& a, const std::string& b) {
  return lower(a) == lower(b);
}

std::string join(const std::vector<std::string>& v, const std::string& sep = ", ") {
  std::string out;
  for (size_t i = 0; i < v.size(); ++i) out += (i ? sep : "") + v[i];
  return out;
}

void require_dir(const fs::path& dir, const std::string& what) {
  if (!fs::is_directory(dir)) throw DataError(dir.string() + ": missing folder (" + what + ")");
}

std::string read_text(const fs::path& p) {
  if (!fs::is_regular_file(p)) throw DataError(p.string() + ": file does not exist");
  std::ifstream in(p, std::ios::binary);
  if (!in) throw DataError(p.string() + ": cannot open file");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

json parse_json(const fs::path& p) {
  const std::string text = read_text(p);
  try {
    return json::parse(text);
  } catch (const json::parse_error& e) {
    std::string msg = e.what();
    const size_t close = msg.find("] ");
    if (msg.rfind("[json.exception", 0) == 0 && close != std::string::npos)
      msg = msg.substr(close + 2);
    throw DataError(p.string() + ": malformed JSON: " + msg);
  }
}

// Typed access to JSON fields, failing with the file and the field named.
const json& field(const json& obj, const char* key, const std::string& what) {
  if (!obj.is_object()) throw DataError(what + ": expected an object");
  const auto it = obj.find(key);
  if (it == obj.end()) throw DataError(what + ": missing field '" + key + "'");
  return *it;
}
const json& array_field(const json& obj, const char* key, const std::string& what) {
  const json& v = field(obj, key, what);
  if (!v.is_array()) throw DataError(what + ": field '" + key + "' is not an array");
  return v;
}
std::string string_field(const json& obj, const char* key, const std::string& what) {
  const json& v = field(obj, key, what);
  if (!v.is_string()) throw DataError(what + ": field '" + key + "' is not a string");
  return v.get<std::string>();
}
long long int_field(const json& obj, const char* key, const std::string& what) {
  const json& v = field(obj, key, what);
  if (!v.is_number_integer()) throw DataError(what + ": field '" + key + "' is not an integer");
  return v.get<long long>();
}
double number(const json& v, const std::string& what) {
  if (!v.is_number()) throw DataError(what + ": expected a number");
  return v.get<double>();
}

cv::Mat read_rgb(const fs::path& p) {
  if (!fs::is_regular_file(p)) throw DataError(p.string() + ": image file does not exist");
  const cv::Mat bgr = cv::imread(p.string(), cv::IMREAD_COLOR);
  if (bgr.empty()) throw DataError(p.string() + ": cannot decode image");
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return rgb;
}

cv::Mat read_label_map(const fs::path& p, const cv::Mat& image) {
  const cv::Mat raw = cv::imread(p.string(), cv::IMREAD_UNCHANGED);
  if (raw.empty()) throw DataError(p.string() + ": cannot decode mask");
  if (raw.size() != image.size())
    throw DataError(p.string() + ": mask size " + std::to_string(raw.cols) + "x" +
                    std::to_string(raw.rows) + " differs from image size " +
                    std::to_string(image.cols) + "x" + std::to_string(image.rows));
  if (raw.depth() != CV_8U && raw.depth() != CV_16U)
    throw DataError(p.string() + ": mask must be an 8- or 16-bit PNG");
  return raw;
}

void check_size(const cv::Mat& image, long long width, long long height, const fs::path& img,
                const std::string& what) {
  if (image.cols != width || image.rows != height)
    throw DataError(what + ": annotated size " + std::to_string(width) + "x" +
                    std::to_string(height) + " differs from image size " +
                    std::to_string(image.cols) + "x" + std::to_string(image.rows) + " of " +
                    img.string());
}

/// The requested labels in the input's own spelling; the defaults that the input has when none
/// is requested.
std::vector<std::string> resolve_labels(const std::vector<std::string>& requested,
                                        const std::vector<std::string>& available,
                                        const std::vector<std::string>& defaults,
                                        const std::string& what) {
  std::vector<std::string> out;
  auto find = [&](const std::string& name) -> const std::string* {
    for (const auto& a : available)
      if (iequal(a, name)) return &a;
    return nullptr;
  };
  if (requested.empty()) {
    for (const auto& d : defaults)
      if (const std::string* a = find(d)) out.push_back(*a);
    if (out.empty())
      throw DataError(what + ": none of the default instrument labels (" + join(defaults) +
                      ") is a class of this input; choose labels from: " + join(available));
    return out;
  }
  std::vector<std::string> unknown;
  for (const auto& r : requested) {
    if (const std::string* a = find(r)) {
      if (std::find(out.begin(), out.end(), *a) == out.end()) out.push_back(*a);
    } else {
      unknown.push_back("'" + r + "'");
    }
  }
  if (!unknown.empty())
    throw DataError(what + ": unknown label" + (unknown.size() > 1 ? "s " : " ") + join(unknown) +
                    "; available: " + (available.empty() ? "(none)" : join(available)));
  return out;
}

void add_unique(std::vector<std::string>& v, const std::string& s) {
  if (std::find(v.begin(), v.end(), s) == v.end()) v.push_back(s);
}

/// Folders holding `left_frames/`: `root` itself, or its sub-folders.
std::vector<fs::path> endovis_sequences(const fs::path& root, const std::string& layout) {
  if (!fs::is_directory(root)) throw DataError(root.string() + ": input folder does not exist");
  if (fs::is_directory(root / "left_frames")) return {root};
  std::vector<fs::path> out;
  for (const auto& e : fs::directory_iterator(root))
    if (e.is_directory() && fs::is_directory(e.path() / "left_frames")) out.push_back(e.path());
  std::sort(out.begin(), out.end());
  if (out.empty())
    throw DataError(root.string() + ": no <sequence>/left_frames/ folder (" + layout + " layout)");
  return out;
}

}  // namespace

// ============================================================================ formats
struct SegmentationImporter::Impl {
  virtual ~Impl() = default;
  virtual SegmentationSample load(size_t i, size_t* unmatched) const = 0;

  std::vector<std::string> ids;
  std::vector<std::string> labels, available;
  size_t instrument_shapes = 0, skipped_shapes = 0;
};

namespace {

using Impl = SegmentationImporter::Impl;

// ---------------------------------------------------------------- EndoVis 2017
struct EndoVis17 : Impl {
  struct Item {
    fs::path image;
    std::vector<fs::path> masks;  // one per chosen instrument present in the sequence
  };
  std::vector<Item> items;

  explicit EndoVis17(const ImportOptions& o) {
    const auto seqs = endovis_sequences(o.input, "EndoVis 2017 instrument_dataset_N");
    // Per sequence: instrument name -> its <Name>_labels folder.
    std::vector<std::map<std::string, fs::path>> folders(seqs.size());
    for (size_t s = 0; s < seqs.size(); ++s) {
      const fs::path gt = seqs[s] / "ground_truth";
      require_dir(gt, "EndoVis 2017 ground_truth/<Instrument>_labels");
      for (const auto& e : fs::directory_iterator(gt)) {
        const std::string n = e.path().filename().string();
        const std::string suffix = "_labels";
        if (e.is_directory() && n.size() > suffix.size() &&
            n.compare(n.size() - suffix.size(), suffix.size(), suffix) == 0) {
          const std::string name = n.substr(0, n.size() - suffix.size());
          folders[s][name] = e.path();
          add_unique(available, name);
        }
      }
      if (folders[s].empty()) throw DataError(gt.string() + ": no <Instrument>_labels folder");
    }
    std::sort(available.begin(), available.end());
    std::vector<std::string> defaults;
    for (const auto& a : available)
      if (lower(a).rfind("other", 0) != 0) defaults.push_back(a);
    labels = resolve_labels(o.labels, available, defaults, o.input);
    for (size_t s = 0; s < seqs.size(); ++s) {
      for (const fs::path img : list_images((seqs[s] / "left_frames").string())) {
        Item it{img, {}};
        for (const auto& l : labels) {
          const auto f = folders[s].find(l);
          if (f == folders[s].end()) continue;  // this instrument is not in this sequence
          const fs::path m = f->second / (img.stem().string() + ".png");
          if (!fs::is_regular_file(m))
            throw DataError(m.string() + ": missing mask for image " + img.string());
          it.masks.push_back(m);
        }
        ids.push_back(seqs[s].filename().string() + "_" + img.stem().string());
        items.push_back(std::move(it));
      }
    }
  }

  SegmentationSample load(size_t i, size_t*) const override {
    const Item& it = items.at(i);
    SegmentationSample s{ids.at(i), read_rgb(it.image), {}};
    s.mask = cv::Mat::zeros(s.image.size(), CV_8UC1);
    for (const auto& m : it.masks) {
      // Part labels (shaft, wrist, clasper) are distinct grey values: any of them is instrument.
      cv::Mat raw = read_label_map(m, s.image), any;
      std::vector<cv::Mat> ch;
      cv::split(raw, ch);
      any = ch[0] > 0;
      for (int c = 1; c < std::min<int>(3, static_cast<int>(ch.size())); ++c) any |= ch[c] > 0;
      s.mask.setTo(1, any);
    }
    return s;
  }
};

// ---------------------------------------------------------------- colour/value label maps
/// Class table of a label-map format: name, and the pixel value(s) that mean it.
struct ClassEntry {
  std::string name;
  cv::Vec3b rgb;  // colour-coded maps
  int value;      // grey / class-id maps
};

/// Foreground where the pixel's class is chosen; counts pixels of no class.
cv::Mat classify(const cv::Mat& raw, const std::vector<ClassEntry>& classes,
                 const std::vector<std::string>& chosen, bool colour, const fs::path& path,
                 size_t* unmatched) {
  std::vector<bool> fg(classes.size());
  for (size_t k = 0; k < classes.size(); ++k)
    fg[k] = std::find(chosen.begin(), chosen.end(), classes[k].name) != chosen.end();
  cv::Mat mask = cv::Mat::zeros(raw.size(), CV_8UC1);
  size_t n_unmatched = 0;
  if (colour) {
    if (raw.channels() < 3 || raw.depth() != CV_8U)
      throw DataError(path.string() + ": expected an 8-bit colour-coded label PNG");
    cv::Mat bgr;
    if (raw.channels() == 4)
      cv::cvtColor(raw, bgr, cv::COLOR_BGRA2BGR);
    else
      bgr = raw;
    std::map<std::uint32_t, int> lut;  // packed RGB -> 0 background, 1 instrument
    for (size_t k = 0; k < classes.size(); ++k) {
      const cv::Vec3b& c = classes[k].rgb;
      const std::uint32_t key = (c[0] << 16) | (c[1] << 8) | c[2];
      lut[key] = std::max(lut[key], fg[k] ? 1 : 0);
    }
    for (int y = 0; y < bgr.rows; ++y) {
      const cv::Vec3b* row = bgr.ptr<cv::Vec3b>(y);
      uchar* out = mask.ptr<uchar>(y);
      for (int x = 0; x < bgr.cols; ++x) {
        const std::uint32_t key = (row[x][2] << 16) | (row[x][1] << 8) | row[x][0];
        const auto f = lut.find(key);
        if (f == lut.end())
          ++n_unmatched;
        else
          out[x] = static_cast<uchar>(f->second);
      }
    }
  } else {
    std::vector<cv::Mat> ch;
    cv::split(raw, ch);
    for (int c = 1; c < std::min<int>(3, static_cast<int>(ch.size())); ++c)
      if (cv::countNonZero(ch[c] != ch[0]) > 0)
        throw DataError(path.string() + ": grey label map has colour channels that differ");
    cv::Mat v;
    ch[0].convertTo(v, CV_32S);
    std::map<int, int> lut;
    for (size_t k = 0; k < classes.size(); ++k)
      lut[classes[k].value] = std::max(lut[classes[k].value], fg[k] ? 1 : 0);
    for (int y = 0; y < v.rows; ++y) {
      const int* row = v.ptr<int>(y);
      uchar* out = mask.ptr<uchar>(y);
      for (int x = 0; x < v.cols; ++x) {
        const auto f = lut.find(row[x]);
        if (f == lut.end())
          ++n_unmatched;
        else
          out[x] = static_cast<uchar>(f->second);
      }
    }
  }
  if (unmatched) *unmatched = n_unmatched;
  return mask;
}

// ---------------------------------------------------------------- EndoVis 2018
std::vector<ClassEntry> read_endovis18_classes(const fs::path& p) {
  const json j = parse_json(p);
  const std::string what = p.string();
  if (!j.is_array()) throw DataError(what + ": expected an array of {name, color, classid}");
  std::vector<ClassEntry> out;
  for (size_t k = 0; k < j.size(); ++k) {
    const std::string w = what + ": class " + std::to_string(k);
    ClassEntry c{
        string_field(j[k], "name", w), {}, static_cast<int>(int_field(j[k], "classid", w))};
    const json& col = array_field(j[k], "color", w);
    if (col.size() != 3) throw DataError(w + ": 'color' must be [r, g, b]");
    for (int ch = 0; ch < 3; ++ch) {
      const double v = number(col[ch], w + ": color");
      if (v < 0 || v > 255 || v != std::floor(v))
        throw DataError(w + ": color values must be 0..255");
      c.rgb[ch] = static_cast<uchar>(v);
    }
    out.push_back(c);
  }
  if (out.empty()) throw DataError(what + ": no class");
  return out;
}

struct EndoVis18 : Impl {
  struct Item {
    fs::path image, mask;
    size_t seq;
  };
  std::vector<Item> items;
  std::vector<std::vector<ClassEntry>> classes;  // per sequence

  explicit EndoVis18(const ImportOptions& o) {
    const auto seqs = endovis_sequences(o.input, "EndoVis 2018 seq_N");
    for (size_t s = 0; s < seqs.size(); ++s) {
      fs::path lj = seqs[s] / "labels.json";
      if (!fs::is_regular_file(lj)) lj = fs::path(o.input) / "labels.json";
      if (!fs::is_regular_file(lj))
        throw DataError((seqs[s] / "labels.json").string() +
                        ": missing (EndoVis 2018 class colours; also looked in the input folder)");
      classes.push_back(read_endovis18_classes(lj));
      for (const auto& c : classes.back()) add_unique(available, c.name);
      require_dir(seqs[s] / "labels", "EndoVis 2018 colour-coded label PNGs");
    }
    labels = resolve_labels(o.labels, available,
                            {"instrument-shaft", "instrument-clasper", "instrument-wrist",
                             "suction-instrument", "ultrasound-probe"},
                            o.input);
    for (size_t s = 0; s < seqs.size(); ++s)
      for (const fs::path img : list_images((seqs[s] / "left_frames").string())) {
        const fs::path m = seqs[s] / "labels" / (img.stem().string() + ".png");
        if (!fs::is_regular_file(m))
          throw DataError(m.string() + ": missing mask for image " + img.string());
        ids.push_back(seqs[s].filename().string() + "_" + img.stem().string());
        items.push_back({img, m, s});
      }
  }

  SegmentationSample load(size_t i, size_t* unmatched) const override {
    const Item& it = items.at(i);
    SegmentationSample s{ids.at(i), read_rgb(it.image), {}};
    const cv::Mat raw = read_label_map(it.mask, s.image);
    // Colour-coded as released; a single-channel map holds class ids.
    s.mask = classify(raw, classes[it.seq], labels, raw.channels() >= 3, it.mask, unmatched);
    return s;
  }
};

// ---------------------------------------------------------------- CholecSeg8k
// Class k's grey value in the watershed masks and its colour in the colour masks (Hong et al.
// 2020, as the dataset's files store them).
const std::vector<ClassEntry>& cholecseg8k_classes() {
  static const std::vector<ClassEntry> k = {{"Black Background", {127, 127, 127}, 50},
                                            {"Abdominal Wall", {210, 140, 140}, 11},
                                            {"Liver", {255, 114, 114}, 21},
                                            {"Gastrointestinal Tract", {231, 70, 156}, 13},
                                            {"Fat", {186, 183, 75}, 12},
                                            {"Grasper", {170, 255, 0}, 31},
                                            {"Connective Tissue", {255, 85, 0}, 23},
                                            {"Blood", {255, 0, 0}, 24},
                                            {"Cystic Duct", {255, 255, 0}, 25},
                                            {"L-hook Electrocautery", {169, 255, 184}, 32},
                                            {"Gallbladder", {255, 160, 165}, 22},
                                            {"Hepatic Vein", {0, 50, 128}, 33},
                                            {"Liver Ligament", {111, 74, 0}, 5}};
  return k;
}

// "frame_80_endo.png" -> "frame_000080": zero-padded so that name order is time order (the
// dataset's frame numbers are not padded, and the folder reader sorts by name).
std::string cholecseg8k_frame_name(const fs::path& frame) {
  const std::string stem = frame.stem().string();
  const std::string core = stem.substr(0, stem.size() - 5);  // without "_endo"
  const std::string prefix = "frame_";
  if (core.rfind(prefix, 0) == 0 && core.size() > prefix.size() &&
      core.size() - prefix.size() <= 6 &&
      std::all_of(core.begin() + prefix.size(), core.end(),
                  [](unsigned char c) { return std::isdigit(c); }))
    return prefix + std::string(6 - (core.size() - prefix.size()), '0') +
           core.substr(prefix.size());
  return core;
}

struct CholecSeg8k : Impl {
  struct Item {
    fs::path image, mask;
    bool colour;
  };
  std::vector<Item> items;

  explicit CholecSeg8k(const ImportOptions& o) {
    const fs::path root(o.input);
    if (!fs::is_directory(root)) throw DataError(o.input + ": input folder does not exist");
    for (const auto& c : cholecseg8k_classes()) available.push_back(c.name);
    labels = resolve_labels(o.labels, available, {"Grasper", "L-hook Electrocautery"}, o.input);
    std::vector<fs::path> frames;
    const std::string tail = "_endo.png";
    for (const auto& e : fs::recursive_directory_iterator(root)) {
      const std::string n = e.path().filename().string();
      if (e.is_regular_file() && n.size() > tail.size() &&
          n.compare(n.size() - tail.size(), tail.size(), tail) == 0)
        frames.push_back(e.path());
    }
    std::sort(frames.begin(), frames.end());
    if (frames.empty())
      throw DataError(o.input + ": no frame_K_endo.png (CholecSeg8k videoNN/videoNN_XXXXX layout)");
    for (const auto& f : frames) {
      const std::string base = f.string().substr(0, f.string().size() - 4);
      const fs::path ws = base + "_watershed_mask.png", col = base + "_color_mask.png";
      if (!fs::is_regular_file(ws) && !fs::is_regular_file(col))
        throw DataError(ws.string() + ": missing mask for image " + f.string() +
                        " (nor is there a _color_mask.png)");
      ids.push_back(f.parent_path().filename().string() + "_" + cholecseg8k_frame_name(f));
      items.push_back(fs::is_regular_file(ws) ? Item{f, ws, false} : Item{f, col, true});
    }
  }

  SegmentationSample load(size_t i, size_t* unmatched) const override {
    const Item& it = items.at(i);
    SegmentationSample s{ids.at(i), read_rgb(it.image), {}};
    s.mask = classify(read_label_map(it.mask, s.image), cholecseg8k_classes(), labels, it.colour,
                      it.mask, unmatched);
    return s;
  }
};

// ---------------------------------------------------------------- polygon formats
struct Shape {
  std::vector<cv::Point2d> polygon;       // kPolygon
  std::vector<std::uint32_t> rle_counts;  // kRle (COCO, column-major over the image)
  cv::Rect mask_box;                      // kBoxMask (CVAT <mask>: row-major runs in a box)
  enum Kind { kPolygon, kRle, kBoxMask } kind = kPolygon;
  std::string what;  // "file: image x: shape k ('label')"
};

struct ShapeItem {
  fs::path image;
  long long width = 0, height = 0;  // as annotated
  std::vector<Shape> shapes;        // of the chosen labels only
  std::string what;
  std::string embedded_from;  // LabelMe JSON whose imageData holds the image
  long video_frame = -1;      // >= 0: `image` is a video and this is the frame's index
};

cv::Mat draw_shapes(const ShapeItem& it, const cv::Mat& image, PixelConvention conv) {
  check_size(image, it.width, it.height, it.image, it.what);
  cv::Mat mask = cv::Mat::zeros(image.size(), CV_8UC1);
  for (const Shape& sh : it.shapes) {
    switch (sh.kind) {
      case Shape::kPolygon:
        fill_polygon(mask, sh.polygon, conv, sh.what);
        break;
      case Shape::kRle:
        mask |= coco_rle_to_mask(sh.rle_counts, image.rows, image.cols, sh.what);
        break;
      case Shape::kBoxMask: {
        if ((sh.mask_box & cv::Rect(0, 0, image.cols, image.rows)) != sh.mask_box)
          throw DataError(sh.what + ": mask box outside the " + std::to_string(image.cols) + "x" +
                          std::to_string(image.rows) + " image");
        std::uint64_t sum = 0;
        for (auto c : sh.rle_counts) sum += c;
        if (sum != static_cast<std::uint64_t>(sh.mask_box.area()))
          throw DataError(sh.what + ": mask RLE counts sum to " + std::to_string(sum) +
                          ", not width*height = " + std::to_string(sh.mask_box.area()));
        std::uint64_t idx = 0;
        for (size_t k = 0; k < sh.rle_counts.size(); ++k) {
          if (k % 2 == 1)
            for (std::uint64_t j = idx; j < idx + sh.rle_counts[k]; ++j)
              mask.at<uchar>(sh.mask_box.y + static_cast<int>(j / sh.mask_box.width),
                             sh.mask_box.x + static_cast<int>(j % sh.mask_box.width)) = 1;
          idx += sh.rle_counts[k];
        }
        break;
      }
    }
  }
  return mask;
}

// Frames of one video read in increasing order (seeking is not frame-exact in every codec): the
// decoder moves on from where the last frame was read and reopens the video only to go back, so
// importing the frames of a CVAT video export in order decodes the video once.
struct VideoCursor {
  fs::path video;
  std::unique_ptr<FrameSource> src;
  long next = 0;  ///< index of the frame the next grab returns

  cv::Mat frame(const fs::path& path, long index, const std::string& what) {
    if (!src || path != video || index < next) {
      src = open_video(path.string());
      video = path;
      next = 0;
    }
    for (; next < index; ++next)
      if (!src->skip())
        throw DataError(what + ": " + path.string() + " ends before frame " +
                        std::to_string(index) + " (it has " + std::to_string(next) + ")");
    SourceFrame f;
    if (!src->grab({}, f))
      throw DataError(what + ": " + path.string() + " ends before frame " + std::to_string(index));
    ++next;
    return f.rgb.clone();
  }
};

struct ShapeFormat : Impl {
  std::vector<ShapeItem> items;
  PixelConvention conv = PixelConvention::kCornerOrigin;

  void add(ShapeItem it, const std::string& id) {
    if (std::find(ids.begin(), ids.end(), id) != ids.end())
      throw DataError(it.what + ": another image has the same name stem '" + id + "'");
    ids.push_back(id);
    items.push_back(std::move(it));
  }
  bool chosen(const std::string& label) const {
    return std::find(labels.begin(), labels.end(), label) != labels.end();
  }
  SegmentationSample load(size_t i, size_t*) const override;
  mutable VideoCursor video;  ///< CVAT for video: the frames are loaded in order
};

cv::Mat decode_base64_image(const std::string& b64, const std::string& what) {
  static const std::string kAlphabet =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::vector<uchar> bytes;
  bytes.reserve(b64.size() * 3 / 4);
  std::uint32_t acc = 0;
  int bits = 0;
  for (char c : b64) {
    if (c == '=' || std::isspace(static_cast<unsigned char>(c))) continue;
    const size_t v = kAlphabet.find(c);
    if (v == std::string::npos) throw DataError(what + ": imageData is not base64");
    acc = (acc << 6) | static_cast<std::uint32_t>(v);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      bytes.push_back(static_cast<uchar>((acc >> bits) & 0xff));
    }
  }
  const cv::Mat bgr = cv::imdecode(bytes, cv::IMREAD_COLOR);
  if (bgr.empty()) throw DataError(what + ": cannot decode the embedded imageData");
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return rgb;
}

SegmentationSample ShapeFormat::load(size_t i, size_t*) const {
  const ShapeItem& it = items.at(i);
  SegmentationSample s{ids.at(i), {}, {}};
  if (it.video_frame >= 0)
    s.image = video.frame(it.image, it.video_frame, it.what);
  else if (!it.embedded_from.empty() && !fs::is_regular_file(it.image))
    s.image = decode_base64_image(string_field(parse_json(it.embedded_from), "imageData", it.what),
                                  it.what);
  else
    s.image = read_rgb(it.image);
  s.mask = draw_shapes(it, s.image, conv);
  return s;
}

// ---------------------------------------------------------------- LabelMe
struct LabelMe : ShapeFormat {
  explicit LabelMe(const ImportOptions& o) {
    conv = PixelConvention::kCentreOrigin;
    const fs::path root(o.input);
    if (!fs::is_directory(root)) throw DataError(o.input + ": input folder does not exist");
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(root))
      if (e.is_regular_file() && lower(e.path().extension().string()) == ".json")
        files.push_back(e.path());
    std::sort(files.begin(), files.end());
    if (files.empty()) throw DataError(o.input + ": no LabelMe *.json file");
    // One pass reads every file (its JSON, with the embedded image, is dropped right away);
    // shapes are kept with their label until the labels are resolved.
    struct Pending {
      ShapeItem item;
      std::vector<std::pair<std::string, std::optional<Shape>>> shapes;  // nullopt: not drawn
    };
    std::vector<Pending> pending;
    for (const auto& f : files) {
      const json j = parse_json(f);
      const std::string what = f.string();
      Pending pd;
      ShapeItem& it = pd.item;
      it.what = what;
      it.image = f.parent_path() / string_field(j, "imagePath", what);
      it.width = int_field(j, "imageWidth", what);
      it.height = int_field(j, "imageHeight", what);
      const auto data = j.find("imageData");
      const bool embedded =
          data != j.end() && data->is_string() && !data->get<std::string>().empty();
      if (embedded) it.embedded_from = what;
      if (!embedded && !fs::is_regular_file(it.image))
        throw DataError(what + ": image " + it.image.string() +
                        " does not exist (and no imageData)");
      const json& shapes = array_field(j, "shapes", what);
      for (size_t k = 0; k < shapes.size(); ++k) {
        const std::string label =
            string_field(shapes[k], "label", what + ": shape " + std::to_string(k));
        add_unique(available, label);
        const std::string sw = what + ": shape " + std::to_string(k) + " ('" + label + "')";
        const auto st = shapes[k].find("shape_type");
        const std::string type =
            st == shapes[k].end() || st->is_null() ? "polygon" : st->get<std::string>();
        std::vector<cv::Point2d> pts;
        for (const auto& p : array_field(shapes[k], "points", sw)) {
          if (!p.is_array() || p.size() != 2) throw DataError(sw + ": a point is not [x, y]");
          pts.emplace_back(number(p[0], sw), number(p[1], sw));
        }
        Shape shape;
        shape.what = sw;
        if (type == "polygon") {
          shape.polygon = pts;
        } else if (type == "rectangle") {
          if (pts.size() != 2) throw DataError(sw + ": a rectangle needs 2 points");
          shape.polygon = {pts[0], {pts[1].x, pts[0].y}, pts[1], {pts[0].x, pts[1].y}};
        } else {
          pd.shapes.emplace_back(label, std::nullopt);  // circle, line, point ...: no area here
          continue;
        }
        pd.shapes.emplace_back(label, std::move(shape));
      }
      pending.push_back(std::move(pd));
    }
    std::sort(available.begin(), available.end());
    labels = resolve_labels(o.labels, available, available, o.input);
    for (size_t d = 0; d < files.size(); ++d) {
      for (auto& [label, shape] : pending[d].shapes) {
        if (!chosen(label)) continue;
        if (!shape) {
          ++skipped_shapes;
          continue;
        }
        pending[d].item.shapes.push_back(std::move(*shape));
        ++instrument_shapes;
      }
      add(std::move(pending[d].item), files[d].stem().string());
    }
  }
};

// ---------------------------------------------------------------- CVAT for images 1.1
std::vector<cv::Point2d> parse_cvat_points(const std::string& s, const std::string& what) {
  std::vector<cv::Point2d> out;
  std::stringstream ss(s);
  std::string pair;
  while (std::getline(ss, pair, ';')) {
    const size_t comma = pair.find(',');
    try {
      if (comma == std::string::npos) throw std::invalid_argument("no comma");
      const std::string xs = pair.substr(0, comma), ys = pair.substr(comma + 1);
      size_t nx = 0, ny = 0;
      const double x = std::stod(xs, &nx);
      const double y = std::stod(ys, &ny);
      if (nx != xs.size() || ny != ys.size()) throw std::invalid_argument("trailing characters");
      out.emplace_back(x, y);
    } catch (const std::exception&) {
      throw DataError(what + ": points must be 'x,y;x,y;...', got '" + pair + "'");
    }
  }
  return out;
}

struct Cvat : ShapeFormat {
  explicit Cvat(const ImportOptions& o) {
    const fs::path file(o.input);
    const XmlElement root = parse_xml(read_text(file), o.input);
    if (root.name != "annotations")
      throw DataError(o.input + ": root element is <" + root.name +
                      ">, expected <annotations> (CVAT for images 1.1)");
    for (const char* path : {"meta/task/labels", "meta/job/labels", "meta/project/labels"})
      if (const XmlElement* ls = root.find_path(path))
        for (const XmlElement* l : ls->children_named("label"))
          if (const XmlElement* n = l->find_path("name")) add_unique(available, n->text);
    const auto images = root.children_named("image");
    for (const XmlElement* img : images)
      for (const auto& sh : img->children)
        if (const std::string* l = sh.find_attr("label")) add_unique(available, *l);
    const auto tracks = root.children_named("track");
    for (const XmlElement* t : tracks)
      if (const std::string* l = t->find_attr("label")) add_unique(available, *l);
    labels = resolve_labels(o.labels, available, available, o.input);
    if (!tracks.empty()) {
      if (!images.empty())
        throw DataError(o.input +
                        ": both <image> and <track> elements (CVAT for images or for "
                        "video, not both)");
      read_video_tracks(root, tracks, o);
      return;
    }
    const fs::path dir = o.images.empty() ? file.parent_path() : fs::path(o.images);
    for (const XmlElement* img : images) {
      const std::string name = img->attr("name", o.input);
      ShapeItem it;
      it.what = o.input + ":" + std::to_string(img->line) + ": image '" + name + "'";
      it.image = dir / name;
      try {
        it.width = std::stoll(img->attr("width", o.input));
        it.height = std::stoll(img->attr("height", o.input));
      } catch (const std::logic_error&) {
        throw DataError(it.what + ": width/height are not integers");
      }
      if (!fs::is_regular_file(it.image))
        throw DataError(it.what + ": image file " + it.image.string() + " does not exist");
      for (const auto& sh : img->children) {
        const std::string* label = sh.find_attr("label");
        if (!label || !chosen(*label)) continue;
        Shape shape;
        shape.what =
            o.input + ":" + std::to_string(sh.line) + ": <" + sh.name + "> ('" + *label + "')";
        if (sh.name == "polygon") {
          shape.polygon = parse_cvat_points(sh.attr("points", o.input), shape.what);
        } else if (sh.name == "mask") {
          // CVAT brush masks: runs over the box, row-major, starting with background.
          shape.kind = Shape::kBoxMask;
          try {
            shape.mask_box = cv::Rect(
                std::stoi(sh.attr("left", o.input)), std::stoi(sh.attr("top", o.input)),
                std::stoi(sh.attr("width", o.input)), std::stoi(sh.attr("height", o.input)));
            std::stringstream ss(sh.attr("rle", o.input));
            std::string tok;
            while (std::getline(ss, tok, ','))
              shape.rle_counts.push_back(static_cast<std::uint32_t>(std::stoul(tok)));
          } catch (const std::logic_error&) {
            throw DataError(shape.what + ": left/top/width/height/rle are not integers");
          }
        } else {
          if (sh.name != "tag") ++skipped_shapes;  // box, polyline, points ...; a tag is no shape
          continue;
        }
        it.shapes.push_back(std::move(shape));
        ++instrument_shapes;
      }
      add(std::move(it), fs::path(name).stem().string());
    }
    if (items.empty()) throw DataError(o.input + ": no <image> element");
  }

  // CVAT for video 1.1: <track label> elements holding <polygon frame outside points> shapes;
  // --images is the video. Every frame that some track has a shape on becomes one image (id
  // VIDEOSTEM_FFFFFF); a shape with outside="1" marks its instrument out of view there.
  void read_video_tracks(const XmlElement& root, const std::vector<const XmlElement*>& tracks,
                         const ImportOptions& o) {
    if (o.images.empty() || !fs::is_regular_file(o.images))
      throw DataError(o.input +
                      ": CVAT for video annotations need --images VIDEO (the video file)");
    long long width = 0, height = 0;
    if (const XmlElement* sz = root.find_path("meta/task/original_size")) {
      const XmlElement *w = sz->find_path("width"), *h = sz->find_path("height");
      try {
        if (w && h) width = std::stoll(w->text), height = std::stoll(h->text);
      } catch (const std::logic_error&) {
        throw DataError(o.input + ": meta/task/original_size is not integer");
      }
    }
    if (width <= 0 || height <= 0)
      throw DataError(o.input + ": no meta/task/original_size width/height (CVAT for video 1.1)");
    std::map<long, ShapeItem> frames;
    for (const XmlElement* t : tracks) {
      const std::string label = t->attr("label", o.input);
      for (const auto& sh : t->children) {
        const std::string what =
            o.input + ":" + std::to_string(sh.line) + ": <" + sh.name + "> ('" + label + "')";
        long frame = -1;
        try {
          size_t n = 0;
          const std::string fs_ = sh.attr("frame", o.input);
          frame = std::stol(fs_, &n);
          if (n != fs_.size() || frame < 0) throw std::invalid_argument("frame");
        } catch (const std::logic_error&) {
          throw DataError(what + ": frame must be a non-negative integer");
        }
        ShapeItem& it = frames[frame];
        if (it.what.empty()) {
          it.what = o.input + ": frame " + std::to_string(frame);
          it.image = o.images;
          it.width = width;
          it.height = height;
          it.video_frame = frame;
        }
        const std::string* outside = sh.find_attr("outside");
        if (!chosen(label) || (outside && *outside == "1")) continue;
        if (sh.name != "polygon") {
          ++skipped_shapes;
          continue;
        }
        Shape shape;
        shape.what = what;
        shape.polygon = parse_cvat_points(sh.attr("points", o.input), what);
        it.shapes.push_back(std::move(shape));
        ++instrument_shapes;
      }
    }
    if (frames.empty()) throw DataError(o.input + ": no shape in any <track>");
    const std::string stem = fs::path(o.images).stem().string();
    for (auto& [frame, it] : frames) {
      char id[32];
      std::snprintf(id, sizeof id, "_%06ld", frame);
      add(std::move(it), stem + id);
    }
  }
};

// ---------------------------------------------------------------- COCO instances
struct Coco : ShapeFormat {
  explicit Coco(const ImportOptions& o) {
    const fs::path file(o.input);
    const json j = parse_json(file);
    std::map<long long, std::string> category;
    for (const auto& c : array_field(j, "categories", o.input)) {
      const std::string name = string_field(c, "name", o.input + ": category");
      category[int_field(c, "id", o.input + ": category '" + name + "'")] = name;
      add_unique(available, name);
    }
    labels = resolve_labels(o.labels, available, available, o.input);
    const fs::path dir = o.images.empty() ? file.parent_path() : fs::path(o.images);
    std::map<long long, size_t> by_id;
    for (const auto& im : array_field(j, "images", o.input)) {
      ShapeItem it;
      const long long id = int_field(im, "id", o.input + ": image");
      const std::string name =
          string_field(im, "file_name", o.input + ": image " + std::to_string(id));
      it.what = o.input + ": image " + std::to_string(id) + " ('" + name + "')";
      it.image = dir / name;
      it.width = int_field(im, "width", it.what);
      it.height = int_field(im, "height", it.what);
      if (!fs::is_regular_file(it.image))
        throw DataError(it.what + ": image file " + it.image.string() + " does not exist");
      if (!by_id.emplace(id, items.size()).second) throw DataError(it.what + ": image id repeated");
      add(std::move(it), fs::path(name).stem().string());
    }
    if (items.empty()) throw DataError(o.input + ": no image");
    const auto anns = j.find("annotations");
    if (anns == j.end() || !anns->is_array())
      throw DataError(o.input + ": missing array 'annotations'");
    for (size_t a = 0; a < anns->size(); ++a) {
      const json& an = (*anns)[a];
      const std::string aw = o.input + ": annotation " + std::to_string(a);
      const long long cat = int_field(an, "category_id", aw);
      const auto c = category.find(cat);
      if (c == category.end())
        throw DataError(aw + ": category_id " + std::to_string(cat) + " is no category");
      const long long img = int_field(an, "image_id", aw);
      const auto im = by_id.find(img);
      if (im == by_id.end())
        throw DataError(aw + ": image_id " + std::to_string(img) + " is no image");
      if (!chosen(c->second)) continue;
      ShapeItem& it = items[im->second];
      const std::string sw = aw + " (image " + std::to_string(img) + ", '" + c->second + "')";
      const json& seg = field(an, "segmentation", sw);
      if (seg.is_array()) {
        for (const auto& poly : seg) {
          if (!poly.is_array() || poly.size() % 2 != 0)
            throw DataError(sw + ": a polygon must be a flat [x0, y0, x1, y1, ...] array");
          Shape shape;
          shape.what = sw;
          for (size_t k = 0; k < poly.size(); k += 2)
            shape.polygon.emplace_back(number(poly[k], sw), number(poly[k + 1], sw));
          it.shapes.push_back(std::move(shape));
        }
      } else if (seg.is_object()) {
        Shape shape;
        shape.what = sw;
        shape.kind = Shape::kRle;
        const json& size = array_field(seg, "size", sw);
        if (size.size() != 2 || !size[0].is_number_integer() || !size[1].is_number_integer())
          throw DataError(sw + ": RLE 'size' must be [height, width]");
        if (size[0].get<long long>() != it.height || size[1].get<long long>() != it.width)
          throw DataError(sw + ": RLE size [" + std::to_string(size[0].get<long long>()) + ", " +
                          std::to_string(size[1].get<long long>()) +
                          "] differs from the image's [" + std::to_string(it.height) + ", " +
                          std::to_string(it.width) + "]");
        const json& counts = field(seg, "counts", sw);
        if (counts.is_string()) {
          shape.rle_counts = coco_rle_decode_string(counts.get<std::string>(), sw);
        } else if (counts.is_array()) {
          for (const auto& v : counts) {
            if (!v.is_number_integer() || v.get<long long>() < 0)
              throw DataError(sw + ": RLE counts must be non-negative integers");
            shape.rle_counts.push_back(static_cast<std::uint32_t>(v.get<long long>()));
          }
        } else {
          throw DataError(sw + ": RLE 'counts' must be a string or an array");
        }
        it.shapes.push_back(std::move(shape));
      } else {
        throw DataError(sw + ": 'segmentation' must be polygons or an RLE object");
      }
      ++instrument_shapes;
    }
  }
};

}  // namespace

// ============================================================================ importer
SegmentationImporter::SegmentationImporter(const ImportOptions& o) {
  if (o.input.empty()) throw DataError("no input given");
  const bool file_input =
      o.format == AnnotationFormat::kCvat || o.format == AnnotationFormat::kCoco;
  if (file_input && !fs::is_regular_file(o.input))
    throw DataError(o.input + ": annotation file does not exist");
  if (!o.images.empty() && !fs::is_directory(o.images) &&
      !(o.format == AnnotationFormat::kCvat && fs::is_regular_file(o.images)))
    throw DataError(o.images + ": image folder does not exist");
  switch (o.format) {
    case AnnotationFormat::kEndoVis17:
      impl_ = std::make_unique<EndoVis17>(o);
      break;
    case AnnotationFormat::kEndoVis18:
      impl_ = std::make_unique<EndoVis18>(o);
      break;
    case AnnotationFormat::kCholecSeg8k:
      impl_ = std::make_unique<CholecSeg8k>(o);
      break;
    case AnnotationFormat::kLabelMe:
      impl_ = std::make_unique<LabelMe>(o);
      break;
    case AnnotationFormat::kCvat:
      impl_ = std::make_unique<Cvat>(o);
      break;
    case AnnotationFormat::kCoco:
      impl_ = std::make_unique<Coco>(o);
      break;
  }
  if (impl_->ids.empty()) throw DataError(o.input + ": no image found");
}

SegmentationImporter::~SegmentationImporter() = default;
SegmentationImporter::SegmentationImporter(SegmentationImporter&&) noexcept = default;
SegmentationImporter& SegmentationImporter::operator=(SegmentationImporter&&) noexcept = default;

size_t SegmentationImporter::size() const {
  return impl_->ids.size();
}
const std::string& SegmentationImporter::id(size_t i) const {
  return impl_->ids.at(i);
}
SegmentationSample SegmentationImporter::load(size_t i, size_t* unmatched_pixels) const {
  if (unmatched_pixels) *unmatched_pixels = 0;
  return impl_->load(i, unmatched_pixels);
}
const std::vector<std::string>& SegmentationImporter::labels() const {
  return impl_->labels;
}
const std::vector<std::string>& SegmentationImporter::available_labels() const {
  return impl_->available;
}
size_t SegmentationImporter::instrument_shapes() const {
  return impl_->instrument_shapes;
}
size_t SegmentationImporter::skipped_shapes() const {
  return impl_->skipped_shapes;
}

}  // namespace lapfov::data
