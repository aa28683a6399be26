// Every finding of the fuzz targets (tools/fuzz.sh, docs/robustness.md), as a
// test that builds its reproducer in code (no committed binaries). A parser
// must reject bad input with deepref::Error naming the file, nothing else.
#include <gtest/gtest.h>

#include <exception>
#include <string>

#include "common/error.h"
#include "renderer/scene/settings.h"

namespace {

/// The message of the deepref::Error that `text` must raise; test failure for
/// success or any other exception.
std::string settingsError(const std::string& text, const std::string& path) {
  try {
    deepref::renderer::parseRenderSettings(text, path);
  } catch (const deepref::Error& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "not a deepref::Error: " << e.what();
    return "";
  }
  ADD_FAILURE() << "accepted: " << text;
  return "";
}

}  // namespace

// fuzz_settings, first minute: a number too large for a double. nlohmann::json
// throws json::out_of_range (406, "number overflow"), which parseRenderSettings
// does not convert (it catches json::parse_error only): std::terminate in the
// fuzz target, and `deepref render` printed nlohmann's bare message without the
// file. Fixed in renderer/scene/settings.cpp (it catches json::exception).
TEST(FuzzRegression, SettingsNumberOverflowIsAnErrorNamingTheFile) {
  const std::string path = "/nonexistent/overflow.json";
  for (const std::string number : {"0.1e999", "-1e400", "1e999999999"}) {
    const std::string message = settingsError("{\n  \"apertureRadius\": " + number + "\n}", path);
    EXPECT_EQ(message.rfind(path + ": ", 0), 0u) << number << ": " << message;
  }
}

// Exponents a double holds stay accepted (in range) or are range errors naming the key.
TEST(FuzzRegression, SettingsExponentsADoubleHoldsStillParse) {
  EXPECT_NO_THROW(deepref::renderer::parseRenderSettings("{\"apertureRadius\": 0.1e1}", "/nonexistent/ok.json"));
  EXPECT_NE(settingsError("{\"apertureRadius\": 1e300}", "/nonexistent/big.json").find("apertureRadius"),
            std::string::npos);
}
