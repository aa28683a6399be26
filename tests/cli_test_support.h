// Helpers for the tests that run the `deepref` command: stdout and stderr
// captured apart (so "exactly one error line on stderr" can be checked), and
// an independent PNG decoder (libpng's simplified API) to read previews back.
#pragma once

#include <gtest/gtest.h>
#include <png.h>

#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "tests/test_support.h"

namespace deepref::testing {

struct SplitResult {
  int exitCode = -1;
  std::string out;  ///< stdout
  std::string err;  ///< stderr
};

inline std::string readText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

inline std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> result;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) result.push_back(line);
  return result;
}

/// Runs deepref with `args`; stderr goes to a file in a scratch folder of its
/// own (never the folder a test inspects for leftovers).
inline SplitResult runDeeprefSplit(const std::string& args) {
  static int counter = 0;
  const std::string errDir = std::string(DEEPREF_TEST_SCRATCH) + "/cli_stderr";
  std::filesystem::create_directories(errDir);
  const std::string errPath = errDir + "/" + std::to_string(::getpid()) + "-" + std::to_string(counter++) + ".txt";
  // The parentheses keep runCommand's trailing 2>&1 from undoing our redirect.
  const CommandResult r = runCommand("( '" + std::string(DEEPREF_CLI) + "' " + args + " 2>'" + errPath + "' )");
  SplitResult split;
  split.exitCode = r.exitCode;
  split.out = r.output;
  split.err = readText(errPath);
  std::filesystem::remove(errPath);
  return split;
}

/// Quotes a path for the shell.
inline std::string q(const std::string& path) { return "'" + path + "'"; }

struct DecodedPng {
  int width = 0, height = 0, channels = 0;
  std::vector<uint8_t> pixels;  ///< row-major, top row first
};

/// Decodes a PNG to 8-bit RGB or RGBA (as stored) with libpng; test failure when unreadable.
inline DecodedPng readPng(const std::string& path) {
  png_image image;
  std::memset(&image, 0, sizeof image);
  image.version = PNG_IMAGE_VERSION;
  DecodedPng out;
  if (!png_image_begin_read_from_file(&image, path.c_str())) {
    ADD_FAILURE() << "libpng cannot read " << path << ": " << image.message;
    return out;
  }
  const bool alpha = image.format & PNG_FORMAT_FLAG_ALPHA;
  image.format = alpha ? PNG_FORMAT_RGBA : PNG_FORMAT_RGB;
  out.width = static_cast<int>(image.width);
  out.height = static_cast<int>(image.height);
  out.channels = alpha ? 4 : 3;
  out.pixels.resize(PNG_IMAGE_SIZE(image));
  if (!png_image_finish_read(&image, nullptr, out.pixels.data(), 0, nullptr))
    ADD_FAILURE() << "libpng cannot decode " << path << ": " << image.message;
  return out;
}

}  // namespace deepref::testing
