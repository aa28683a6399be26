#include "common/memory_budget.h"

#include <atomic>
#include <cctype>
#include <cstdio>

#include "common/error.h"

namespace deepref {
namespace {

std::atomic<uint64_t> gBudget{kDefaultMemoryBudget};
std::atomic<bool> gFromCommandLine{false};

}  // namespace

uint64_t memoryBudget() { return gBudget.load(std::memory_order_relaxed); }

void setMemoryBudget(uint64_t bytes, bool fromCommandLine) {
  gBudget.store(bytes, std::memory_order_relaxed);
  gFromCommandLine.store(fromCommandLine, std::memory_order_relaxed);
}

bool memoryBudgetFromCommandLine() { return gFromCommandLine.load(std::memory_order_relaxed); }

bool parseMemorySize(const std::string& text, uint64_t& bytes) {
  size_t i = 0;
  uint64_t value = 0;
  while (i < text.size() && std::isdigit(static_cast<unsigned char>(text[i]))) {
    if (value > (kMaxMemoryBudget * 10)) return false;  // far too large already
    value = value * 10 + uint64_t(text[i] - '0');
    ++i;
  }
  if (i == 0) return false;
  int shift = 0;
  if (i < text.size()) {
    switch (std::toupper(static_cast<unsigned char>(text[i]))) {
      case 'K': shift = 10; break;
      case 'M': shift = 20; break;
      case 'G': shift = 30; break;
      case 'T': shift = 40; break;
      default: return false;
    }
    ++i;
    if (i < text.size() && std::toupper(static_cast<unsigned char>(text[i])) == 'B') ++i;
  }
  if (i != text.size() || value > (kMaxMemoryBudget >> shift)) return false;
  bytes = value << shift;
  return bytes >= kMinMemoryBudget && bytes <= kMaxMemoryBudget;
}

std::string formatBytes(uint64_t bytes) {
  const char* const units[] = {"KiB", "MiB", "GiB", "TiB", "PiB"};
  if (bytes < 1024) return std::to_string(bytes) + " bytes";
  double v = double(bytes) / 1024.0;
  int u = 0;
  while (v >= 1024.0 && u < 4) {
    v /= 1024.0;
    ++u;
  }
  char text[32];
  std::snprintf(text, sizeof text, v < 10.0 ? "%.1f %s" : "%.0f %s", v, units[u]);
  return text;
}

void checkMemoryBudget(const std::string& what, uint64_t bytes) {
  if (bytes <= memoryBudget()) return;
  throw Error(what + " needs " + formatBytes(bytes) + ", more than the memory budget of " +
              formatBytes(memoryBudget()) + " (--max-memory)");
}

}  // namespace deepref
