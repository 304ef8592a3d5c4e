#include "io/middlebury_calib.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>

#include "io/base/check.h"
#include "io/base/string_util.h"
#include "io/base/file_util.h"

namespace igev::io {
namespace {

// "[a b c; d e f; g h i]" -> 9 values (commas accepted as separators too).
bool ParseMatrix3(const std::string& text, double* m) {
  std::string t = Trim(text);
  if (t.size() < 2 || t.front() != '[' || t.back() != ']') return false;
  t = t.substr(1, t.size() - 2);
  for (char& c : t) {
    if (c == ';' || c == ',') c = ' ';
  }
  std::istringstream in(t);
  int n = 0;
  std::string token;
  while (in >> token) {
    if (n >= 9 || !ParseDouble(token, &m[n])) return false;
    ++n;
  }
  return n == 9;
}

}  // namespace

MiddleburyCalib ReadMiddleburyCalib(std::istream& in, const std::string& source) {
  std::map<std::string, std::string> values;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    line = Trim(line);
    if (line.empty() || line[0] == '#') continue;
    const size_t eq = line.find('=');
    if (eq == std::string::npos) THROW_DATA_ERROR(source) << "line " << line_no << ": expected key=value, got '" << line << "'";
    values[Trim(line.substr(0, eq))] = Trim(line.substr(eq + 1));
  }
  auto need = [&](const char* key) -> const std::string& {
    auto it = values.find(key);
    if (it == values.end()) THROW_DATA_ERROR(source) << "calib.txt has no '" << key << "' entry";
    return it->second;
  };
  auto number = [&](const char* key, double* value) {
    if (values.count(key) && !ParseDouble(values[key], value)) {
      THROW_DATA_ERROR(source) << "bad number for '" << key << "': '" << values[key] << "'";
    }
  };
  auto positive_int = [&](const char* key, int* value) {
    if (values.count(key) && (!ParseInt(values[key], value) || *value <= 0)) {
      THROW_DATA_ERROR(source) << "'" << key << "' must be a positive integer, got '" << values[key] << "'";
    }
  };
  MiddleburyCalib calib;
  if (!ParseMatrix3(need("cam0"), calib.cam0)) THROW_DATA_ERROR(source) << "bad cam0 matrix '" << values["cam0"] << "'";
  if (values.count("cam1")) {
    if (!ParseMatrix3(values["cam1"], calib.cam1)) THROW_DATA_ERROR(source) << "bad cam1 matrix '" << values["cam1"] << "'";
    calib.has_cam1 = true;
  }
  need("baseline");
  number("baseline", &calib.baseline);
  number("doffs", &calib.doffs);
  positive_int("width", &calib.width);
  positive_int("height", &calib.height);
  positive_int("ndisp", &calib.ndisp);
  if (values.count("isint") && !ParseInt(values["isint"], &calib.isint)) {
    THROW_DATA_ERROR(source) << "bad integer for 'isint': '" << values["isint"] << "'";
  }
  number("vmin", &calib.vmin);
  number("vmax", &calib.vmax);
  number("dyavg", &calib.dyavg);
  number("dymax", &calib.dymax);
  if (!(calib.cam0[0] > 0) || !(calib.cam0[4] > 0)) THROW_DATA_ERROR(source) << "cam0 focal length must be > 0";
  if (!(calib.baseline > 0)) THROW_DATA_ERROR(source) << "baseline must be > 0, got " << calib.baseline;
  return calib;
}

MiddleburyCalib ReadMiddleburyCalib(const std::string& path) {
  std::ifstream in = OpenInputFile(path, /*binary=*/false);
  return ReadMiddleburyCalib(in, path);
}

}  // namespace igev::io
