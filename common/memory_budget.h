// The memory budget (--max-memory, settings key maxMemory): how many bytes one
// deepref process may plan to allocate for an input or a render. Every reader
// of a deep file and the renderer estimate what they need from the header (or
// the scene) before allocating and refuse with one line giving that size when
// it is over the budget. The default is fixed (kDefaultMemoryBudget), not taken
// from the machine, so that a job behaves the same everywhere.
//
// The budget is one process-wide value: the deepref executable sets it once
// from its command line, before any work (library code only reads it).
#pragma once

#include <cstdint>
#include <string>

namespace deepref {

/// 8 GiB.
inline constexpr uint64_t kDefaultMemoryBudget = uint64_t{8} << 30;
/// Smallest and largest budget accepted: 1 MiB .. 1 PiB.
inline constexpr uint64_t kMinMemoryBudget = uint64_t{1} << 20;
inline constexpr uint64_t kMaxMemoryBudget = uint64_t{1} << 50;

/// The budget in bytes (kDefaultMemoryBudget unless setMemoryBudget was called).
uint64_t memoryBudget();
/// Sets the budget; `fromCommandLine` records that --max-memory gave it (a
/// settings file's maxMemory then does not override it).
void setMemoryBudget(uint64_t bytes, bool fromCommandLine);
/// True when the budget was given on the command line.
bool memoryBudgetFromCommandLine();

/// Parses "SIZE" as a whole number of bytes with an optional K, M, G or T suffix
/// (powers of 1024, upper or lower case, an optional trailing B: "256M", "8GiB"
/// is not accepted, "8G" and "8GB" are). Returns false for anything else or a value
/// outside kMinMemoryBudget..kMaxMemoryBudget.
bool parseMemorySize(const std::string& text, uint64_t& bytes);

/// "3.2 GiB", "640 MiB", "12 KiB", "100 bytes".
std::string formatBytes(uint64_t bytes);

/// Throws deepref::Error("<what> needs <N>, more than the memory budget of <B>
/// (--max-memory)") when `bytes` is over memoryBudget().
void checkMemoryBudget(const std::string& what, uint64_t bytes);

}  // namespace deepref
