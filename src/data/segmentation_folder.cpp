#include "lapfov/data/segmentation_folder.hpp"

#include <algorithm>
#include <filesystem>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace lapfov::data {
namespace fs = std::filesystem;

namespace {

bool is_image_file(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return ext == ".png";
}

}  // namespace

SegmentationFolder::SegmentationFolder(const std::string& dir) : dir_(dir) {
  const fs::path images = fs::path(dir) / "images";
  const fs::path masks = fs::path(dir) / "masks";
  if (!fs::is_directory(dir)) throw DataError(dir + ": segmentation folder does not exist");
  if (!fs::is_directory(images)) throw DataError(dir + ": missing images/ folder");
  if (!fs::is_directory(masks)) throw DataError(dir + ": missing masks/ folder");
  for (const auto& entry : fs::directory_iterator(images)) {
    if (entry.is_regular_file() && is_image_file(entry.path()))
      ids_.push_back(entry.path().stem().string());
  }
  if (ids_.empty()) throw DataError(images.string() + ": folder holds no .png image");
  std::sort(ids_.begin(), ids_.end());
  for (const auto& id : ids_) {
    const fs::path m = masks / (id + ".png");
    if (!fs::is_regular_file(m))
      throw DataError(m.string() + ": missing mask for image " + (images / (id + ".png")).string());
  }
}

std::string SegmentationFolder::image_path(size_t i) const {
  return (fs::path(dir_) / "images" / (ids_.at(i) + ".png")).string();
}

std::string SegmentationFolder::mask_path(size_t i) const {
  return (fs::path(dir_) / "masks" / (ids_.at(i) + ".png")).string();
}

cv::Mat binarize_mask(const cv::Mat& raw, const std::string& what) {
  if (raw.empty()) throw DataError(what + ": empty mask");
  cv::Mat gray;
  if (raw.channels() == 1) {
    gray = raw;
  } else {
    // Colour-saved masks are accepted when they are grey (all channels equal); anything else is
    // a label map this reader cannot interpret as tip/background.
    std::vector<cv::Mat> ch;
    cv::split(raw, ch);
    const int n = std::min(raw.channels(), 3);
    for (int c = 1; c < n; ++c) {
      if (cv::countNonZero(ch[c] != ch[0]) > 0)
        throw DataError(what + ": mask has colour channels that differ; expected a grey mask");
    }
    gray = ch[0];
  }
  cv::Mat gray16;
  gray.convertTo(gray16, CV_32S);
  double lo = 0, hi = 0;
  cv::minMaxLoc(gray16, &lo, &hi);
  if (hi > 0) {
    const int n_hi = cv::countNonZero(gray16 == static_cast<int>(hi));
    const int n_nz = cv::countNonZero(gray16);
    if (n_hi != n_nz)
      throw DataError(what + ": mask is not binary (values other than 0 and " +
                      std::to_string(static_cast<int>(hi)) + ")");
  }
  cv::Mat out = gray16 > 0;  // 0/255
  out.convertTo(out, CV_8U, 1.0 / 255.0);
  return out;
}

SegmentationSample SegmentationFolder::load(size_t i) const {
  SegmentationSample s;
  s.id = ids_.at(i);
  const std::string ip = image_path(i), mp = mask_path(i);
  cv::Mat bgr = cv::imread(ip, cv::IMREAD_COLOR);
  if (bgr.empty()) throw DataError(ip + ": cannot decode image (corrupt or not a PNG)");
  cv::cvtColor(bgr, s.image, cv::COLOR_BGR2RGB);
  cv::Mat raw = cv::imread(mp, cv::IMREAD_UNCHANGED);
  if (raw.empty()) throw DataError(mp + ": cannot decode mask (corrupt or not a PNG)");
  if (raw.size() != s.image.size())
    throw DataError(mp + ": mask size " + std::to_string(raw.cols) + "x" +
                    std::to_string(raw.rows) + " differs from image size " +
                    std::to_string(s.image.cols) + "x" + std::to_string(s.image.rows));
  s.mask = binarize_mask(raw, mp);
  return s;
}

std::vector<SegmentationSample> SegmentationFolder::load_all() const {
  std::vector<SegmentationSample> out;
  out.reserve(size());
  for (size_t i = 0; i < size(); ++i) out.push_back(load(i));
  return out;
}

SegmentationFolderWriter::SegmentationFolderWriter(const std::string& dir) : dir_(dir) {
  const fs::path images = fs::path(dir) / "images";
  if (fs::is_directory(images)) {
    for (const auto& entry : fs::directory_iterator(images))
      if (entry.is_regular_file() && is_image_file(entry.path()))
        throw DataError(dir + ": already holds a segmentation set (images/" +
                        entry.path().filename().string() + "); write into a new folder");
  }
  std::error_code ec;
  fs::create_directories(images, ec);
  if (!ec) fs::create_directories(fs::path(dir) / "masks", ec);
  if (ec) throw std::runtime_error(dir + ": cannot create the folder: " + ec.message());
}

SegmentationFolderWriter::~SegmentationFolderWriter() {
  if (finished_) return;
  std::error_code ec;  // best effort: a destructor must not throw
  for (const auto& id : written_) {
    fs::remove(fs::path(dir_) / "images" / (id + ".png"), ec);
    fs::remove(fs::path(dir_) / "masks" / (id + ".png"), ec);
  }
  // The folders too, where nothing else is in them (fs::remove leaves a non-empty folder alone).
  for (const char* sub : {"images", "masks"}) fs::remove(fs::path(dir_) / sub, ec);
  fs::remove(fs::path(dir_), ec);
}

void SegmentationFolderWriter::write(const SegmentationSample& s) {
  if (s.id.empty() || s.id.find('/') != std::string::npos)
    throw DataError(dir_ + ": bad sample id '" + s.id + "'");
  if (std::find(written_.begin(), written_.end(), s.id) != written_.end())
    throw DataError(dir_ + ": sample id '" + s.id + "' written twice (two inputs share a name)");
  if (s.image.type() != CV_8UC3 || s.mask.type() != CV_8UC1 || s.image.size() != s.mask.size())
    throw DataError(dir_ + ": sample '" + s.id +
                    "': image must be 8-bit RGB and mask 8-bit of "
                    "the same size");
  double hi = 0;
  cv::minMaxLoc(s.mask, nullptr, &hi);
  if (hi > 1) throw DataError(dir_ + ": sample '" + s.id + "': mask values must be 0/1");
  const fs::path ip = fs::path(dir_) / "images" / (s.id + ".png");
  const fs::path mp = fs::path(dir_) / "masks" / (s.id + ".png");
  cv::Mat bgr;
  cv::cvtColor(s.image, bgr, cv::COLOR_RGB2BGR);
  written_.push_back(s.id);  // before writing, so a half-written pair is removed too
  if (!cv::imwrite(ip.string(), bgr) || !cv::imwrite(mp.string(), s.mask * 255))
    throw std::runtime_error(ip.parent_path().parent_path().string() + ": cannot write sample '" +
                             s.id + "'");
}

}  // namespace lapfov::data
