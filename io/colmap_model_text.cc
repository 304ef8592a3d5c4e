// COLMAP sparse model text format (cameras.txt, images.txt, points3D.txt), as COLMAP's
// reconstruction_io_text.cc reads and writes it:
//   cameras.txt : "CAMERA_ID MODEL_NAME WIDTH HEIGHT PARAMS..."
//   images.txt  : "IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME", then one line "X Y POINT3D_ID ..."
//                 (may be empty; POINT3D_ID -1 = none)
//   points3D.txt: "POINT3D_ID X Y Z R G B ERROR IMAGE_ID POINT2D_IDX ..."
// '#' lines are comments; blank lines between records are skipped (but the 2-D point line that
// follows an image line is taken as is, even when empty).
#include <charconv>
#include <cmath>
#include <fstream>
#include <istream>
#include <ostream>
#include <sstream>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/colmap_model.h"

namespace igev::io {
namespace {

std::vector<std::string> SplitWords(const std::string& line) {
  std::vector<std::string> words;
  std::istringstream stream(line);
  std::string word;
  while (stream >> word) words.push_back(word);
  return words;
}

bool IsSkippable(const std::string& line) {
  const size_t first = line.find_first_not_of(" \t\r");
  return first == std::string::npos || line[first] == '#';
}

// Line-oriented reader that knows the line number for error messages.
class LineReader {
 public:
  LineReader(std::istream& in, const std::string& source) : in_(in), source_(source) {}

  // Next non-comment, non-blank line; false at the end.
  bool NextRecord(std::string* line) {
    while (NextLine(line)) {
      if (!IsSkippable(*line)) return true;
    }
    return false;
  }

  // The very next line, whatever it holds; false at the end.
  bool NextLine(std::string* line) {
    if (!std::getline(in_, *line)) {
      if (in_.bad()) THROW_DATA_ERROR(source_) << "read error";
      return false;
    }
    if (!line->empty() && line->back() == '\r') line->pop_back();
    ++line_no_;
    return true;
  }

  template <typename T>
  T ParseInteger(const std::string& word, const char* what) const {
    T value{};
    const auto [ptr, ec] = std::from_chars(word.data(), word.data() + word.size(), value);
    if (ec != std::errc() || ptr != word.data() + word.size()) {
      THROW_DATA_ERROR(source_) << "line " << line_no_ << ": bad " << what << " '" << word << "'";
    }
    return value;
  }

  double ParseFinite(const std::string& word, const char* what) const {
    double value = 0;
    const auto [ptr, ec] = std::from_chars(word.data(), word.data() + word.size(), value);
    if (ec != std::errc() || ptr != word.data() + word.size()) {
      THROW_DATA_ERROR(source_) << "line " << line_no_ << ": bad " << what << " '" << word << "'";
    }
    if (!std::isfinite(value)) {
      THROW_DATA_ERROR(source_) << "line " << line_no_ << ": non-finite " << what << " '" << word << "'";
    }
    return value;
  }

  // The error field of points3D may legitimately be -1 or nan in files of other tools.
  double ParseAny(const std::string& word, const char* what) const {
    double value = 0;
    const auto [ptr, ec] = std::from_chars(word.data(), word.data() + word.size(), value);
    if (ec != std::errc() || ptr != word.data() + word.size()) {
      THROW_DATA_ERROR(source_) << "line " << line_no_ << ": bad " << what << " '" << word << "'";
    }
    return value;
  }

  void ExpectWords(const std::vector<std::string>& words, size_t min_count, const char* what) const {
    if (words.size() < min_count) {
      THROW_DATA_ERROR(source_) << "line " << line_no_ << ": " << what << " needs at least " << min_count
                                << " fields, got " << words.size();
    }
  }

  int line_no() const { return line_no_; }
  const std::string& source() const { return source_; }

 private:
  std::istream& in_;
  const std::string& source_;
  int line_no_ = 0;
};

// Shortest text that reads back to the same double, so text round trips are exact.
std::string Num(double value) {
  char buf[64];
  const auto [ptr, ec] = std::to_chars(buf, buf + sizeof(buf), value);
  THROW_CHECK(ec == std::errc());
  return std::string(buf, ptr);
}

}  // namespace

std::map<camera_t, Camera> ReadCamerasText(std::istream& in, const std::string& source) {
  LineReader reader(in, source);
  std::map<camera_t, Camera> cameras;
  std::string line;
  while (reader.NextRecord(&line)) {
    const std::vector<std::string> words = SplitWords(line);
    reader.ExpectWords(words, 4, "a camera line (CAMERA_ID MODEL WIDTH HEIGHT PARAMS...)");
    Camera camera;
    camera.camera_id = reader.ParseInteger<camera_t>(words[0], "CAMERA_ID");
    bool known = false;
    for (int id = 0; IsKnownCameraModel(id); ++id) {
      if (CameraModelName(id) == words[1]) {
        camera.model_id = id;
        known = true;
      }
    }
    if (!known) {
      THROW_DATA_ERROR(source) << "line " << reader.line_no() << ": unknown camera model '" << words[1] << "'";
    }
    camera.width = reader.ParseInteger<uint64_t>(words[2], "WIDTH");
    camera.height = reader.ParseInteger<uint64_t>(words[3], "HEIGHT");
    if (camera.width == 0 || camera.height == 0) {
      THROW_DATA_ERROR(source) << "line " << reader.line_no() << ": camera size must be positive";
    }
    const size_t expected = CameraModelNumParams(camera.model_id);
    if (words.size() - 4 != expected) {
      THROW_DATA_ERROR(source) << "line " << reader.line_no() << ": camera " << camera.camera_id << " ("
                               << words[1] << ") has " << words.size() - 4 << " parameters, expected " << expected;
    }
    for (size_t i = 4; i < words.size(); ++i) camera.params.push_back(reader.ParseFinite(words[i], "camera parameter"));
    if (!cameras.emplace(camera.camera_id, camera).second) {
      THROW_DATA_ERROR(source) << "line " << reader.line_no() << ": duplicate CAMERA_ID " << camera.camera_id;
    }
  }
  return cameras;
}

std::map<image_t, Image> ReadImagesText(std::istream& in, const std::string& source) {
  LineReader reader(in, source);
  std::map<image_t, Image> images;
  std::string line;
  while (reader.NextRecord(&line)) {
    const std::vector<std::string> words = SplitWords(line);
    reader.ExpectWords(words, 10, "an image line (IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME)");
    Image image;
    image.image_id = reader.ParseInteger<image_t>(words[0], "IMAGE_ID");
    for (int k = 0; k < 4; ++k) image.qvec(k) = reader.ParseFinite(words[1 + k], "quaternion");
    for (int k = 0; k < 3; ++k) image.tvec(k) = reader.ParseFinite(words[5 + k], "translation");
    if (!(image.qvec.norm() > 0)) {
      THROW_DATA_ERROR(source) << "line " << reader.line_no() << ": zero quaternion for image " << image.image_id;
    }
    image.camera_id = reader.ParseInteger<camera_t>(words[8], "CAMERA_ID");
    // The name is the rest of the line, so names with spaces survive a round trip.
    {
      std::istringstream stream(line);
      std::string skip;
      for (int k = 0; k < 9; ++k) stream >> skip;
      std::getline(stream, image.name);
      const size_t first = image.name.find_first_not_of(" \t");
      const size_t last = image.name.find_last_not_of(" \t\r");
      image.name = image.name.substr(first, last - first + 1);
    }
    std::string points_line;
    if (reader.NextLine(&points_line)) {
      const std::vector<std::string> p = SplitWords(points_line);
      if (p.size() % 3 != 0) {
        THROW_DATA_ERROR(source) << "line " << reader.line_no() << ": 2-D point line of image " << image.image_id
                                 << " has " << p.size() << " fields, expected triples X Y POINT3D_ID";
      }
      image.points2D.reserve(p.size() / 3);
      for (size_t i = 0; i < p.size(); i += 3) {
        Point2D point;
        point.xy.x() = reader.ParseFinite(p[i], "2-D point x");
        point.xy.y() = reader.ParseFinite(p[i + 1], "2-D point y");
        point.point3D_id =
            p[i + 2] == "-1" ? kInvalidPoint3DId : reader.ParseInteger<point3D_t>(p[i + 2], "POINT3D_ID");
        image.points2D.push_back(point);
      }
    }
    const image_t id = image.image_id;
    if (!images.emplace(id, std::move(image)).second) {
      THROW_DATA_ERROR(source) << "line " << reader.line_no() << ": duplicate IMAGE_ID " << id;
    }
  }
  return images;
}

std::map<point3D_t, Point3D> ReadPoints3DText(std::istream& in, const std::string& source) {
  LineReader reader(in, source);
  std::map<point3D_t, Point3D> points;
  std::string line;
  while (reader.NextRecord(&line)) {
    const std::vector<std::string> words = SplitWords(line);
    reader.ExpectWords(words, 8, "a point line (POINT3D_ID X Y Z R G B ERROR TRACK...)");
    if ((words.size() - 8) % 2 != 0) {
      THROW_DATA_ERROR(source) << "line " << reader.line_no() << ": track has an odd number of fields";
    }
    Point3D point;
    point.point3D_id = reader.ParseInteger<point3D_t>(words[0], "POINT3D_ID");
    for (int k = 0; k < 3; ++k) point.xyz(k) = reader.ParseFinite(words[1 + k], "coordinate");
    for (int k = 0; k < 3; ++k) {
      const int c = reader.ParseInteger<int>(words[4 + k], "colour");
      if (c < 0 || c > 255) THROW_DATA_ERROR(source) << "line " << reader.line_no() << ": colour " << c << " out of range";
      point.rgb(k) = static_cast<uint8_t>(c);
    }
    point.error = reader.ParseAny(words[7], "ERROR");
    point.track.reserve((words.size() - 8) / 2);
    for (size_t i = 8; i < words.size(); i += 2) {
      TrackElement el;
      el.image_id = reader.ParseInteger<image_t>(words[i], "track IMAGE_ID");
      el.point2D_idx = reader.ParseInteger<uint32_t>(words[i + 1], "track POINT2D_IDX");
      point.track.push_back(el);
    }
    const point3D_t id = point.point3D_id;
    if (!points.emplace(id, std::move(point)).second) {
      THROW_DATA_ERROR(source) << "line " << reader.line_no() << ": duplicate POINT3D_ID " << id;
    }
  }
  return points;
}

std::map<camera_t, Camera> ReadCamerasText(const std::string& path) {
  std::ifstream in = OpenInputFile(path, /*binary=*/false);
  return ReadCamerasText(in, path);
}

std::map<image_t, Image> ReadImagesText(const std::string& path) {
  std::ifstream in = OpenInputFile(path, /*binary=*/false);
  return ReadImagesText(in, path);
}

std::map<point3D_t, Point3D> ReadPoints3DText(const std::string& path) {
  std::ifstream in = OpenInputFile(path, /*binary=*/false);
  return ReadPoints3DText(in, path);
}

void WriteCamerasText(std::ostream& out, const std::map<camera_t, Camera>& cameras) {
  out << "# Camera list with one line of data per camera:\n"
      << "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n"
      << "# Number of cameras: " << cameras.size() << "\n";
  for (const auto& [id, camera] : cameras) {
    THROW_CHECK_EQ(static_cast<int>(camera.params.size()), CameraModelNumParams(camera.model_id))
        << "camera " << id << " has the wrong number of parameters";
    out << camera.camera_id << " " << CameraModelName(camera.model_id) << " " << camera.width << " "
        << camera.height;
    for (double p : camera.params) out << " " << Num(p);
    out << "\n";
  }
}

void WriteImagesText(std::ostream& out, const std::map<image_t, Image>& images) {
  size_t observations = 0;
  for (const auto& [id, image] : images) observations += image.points2D.size();
  out << "# Image list with two lines of data per image:\n"
      << "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n"
      << "#   POINTS2D[] as (X, Y, POINT3D_ID)\n"
      << "# Number of images: " << images.size() << ", mean observations per image: "
      << (images.empty() ? 0.0 : static_cast<double>(observations) / images.size()) << "\n";
  for (const auto& [id, image] : images) {
    THROW_CHECK(image.name.find('\n') == std::string::npos && !image.name.empty())
        << "image " << id << ": name must be non-empty and on one line";
    out << image.image_id;
    for (int k = 0; k < 4; ++k) out << " " << Num(image.qvec(k));
    for (int k = 0; k < 3; ++k) out << " " << Num(image.tvec(k));
    out << " " << image.camera_id << " " << image.name << "\n";
    for (size_t i = 0; i < image.points2D.size(); ++i) {
      const Point2D& p = image.points2D[i];
      out << (i ? " " : "") << Num(p.xy.x()) << " " << Num(p.xy.y()) << " ";
      if (p.point3D_id == kInvalidPoint3DId) {
        out << -1;
      } else {
        out << p.point3D_id;
      }
    }
    out << "\n";
  }
}

void WritePoints3DText(std::ostream& out, const std::map<point3D_t, Point3D>& points3D) {
  size_t track_total = 0;
  for (const auto& [id, point] : points3D) track_total += point.track.size();
  out << "# 3D point list with one line of data per point:\n"
      << "#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)\n"
      << "# Number of points: " << points3D.size() << ", mean track length: "
      << (points3D.empty() ? 0.0 : static_cast<double>(track_total) / points3D.size()) << "\n";
  for (const auto& [id, point] : points3D) {
    out << point.point3D_id;
    for (int k = 0; k < 3; ++k) out << " " << Num(point.xyz(k));
    for (int k = 0; k < 3; ++k) out << " " << static_cast<int>(point.rgb(k));
    out << " " << Num(point.error);
    for (const TrackElement& el : point.track) out << " " << el.image_id << " " << el.point2D_idx;
    out << "\n";
  }
}

}  // namespace igev::io
