#include <algorithm>
#include <atomic>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "common/atomic_file.h"
#include "common/atomic_file_detail.h"
#include "common/error.h"

namespace deepref {

namespace {

std::string keyOf(const std::string& path) {
  std::error_code ec;
  return std::filesystem::absolute(path, ec).lexically_normal().string();
}

}  // namespace

struct OutputSet::Impl {
  std::vector<std::string> order;  ///< keys, in commit order
  std::vector<std::string> names;  ///< the same, as the command named them
  mutable std::mutex mutex;
  std::vector<std::unique_ptr<detail::PendingOutput>> finished;  ///< in the order they finished

  const detail::PendingOutput* find(const std::string& key) const {
    for (const auto& p : finished)
      if (p->key == key) return p.get();
    return nullptr;
  }
};

namespace {
std::atomic<OutputSet::Impl*> gActive{nullptr};
}

namespace detail {

bool deferToOutputSet(std::unique_ptr<PendingOutput>& output) {
  OutputSet::Impl* set = gActive.load();
  if (!set) return false;
  std::lock_guard<std::mutex> lock(set->mutex);
  if (set->find(output->key)) throw Error(output->given + ": written twice in one command");
  set->finished.push_back(std::move(output));
  return true;
}

}  // namespace detail

OutputSet::OutputSet(const std::vector<std::string>& order) : impl_(std::make_unique<Impl>()) {
  for (const std::string& path : order) {
    if (path.empty()) continue;
    impl_->order.push_back(keyOf(path));
    impl_->names.push_back(path);
  }
  Impl* expected = nullptr;
  if (!gActive.compare_exchange_strong(expected, impl_.get()))
    throw Error("internal: a second output set was opened while one is active");
}

OutputSet::~OutputSet() {
  Impl* mine = impl_.get();
  gActive.compare_exchange_strong(mine, nullptr);
  // impl_'s destructor discards every temporary not committed.
}

std::string OutputSet::readablePath(const std::string& finalPath) const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  const detail::PendingOutput* p = impl_->find(keyOf(finalPath));
  if (!p) throw Error(finalPath + ": not finished yet, cannot be read back");
  return p->tempPath;
}

void OutputSet::commit() {
  Impl* mine = impl_.get();
  gActive.compare_exchange_strong(mine, nullptr);  // from here on, commits go straight in place
  std::lock_guard<std::mutex> lock(impl_->mutex);
  std::string missing;
  for (size_t i = 0; i < impl_->order.size(); ++i)
    if (!impl_->find(impl_->order[i])) missing += (missing.empty() ? "" : ", ") + impl_->names[i];
  if (!missing.empty()) throw Error("outputs not finished, nothing written: " + missing);
  std::vector<detail::PendingOutput*> sequence;
  for (const std::string& key : impl_->order)
    for (const auto& p : impl_->finished)
      if (p->key == key) sequence.push_back(p.get());
  for (const auto& p : impl_->finished)
    if (std::find(impl_->order.begin(), impl_->order.end(), p->key) == impl_->order.end()) sequence.push_back(p.get());
  std::string done;
  for (detail::PendingOutput* p : sequence) {
    try {
      detail::place(*p);
    } catch (const Error& e) {
      throw Error(std::string(e.what()) + (done.empty() ? "" : " (already written: " + done + ")"));
    }
    done += (done.empty() ? "" : ", ") + p->given;
  }
  impl_->finished.clear();
}

}  // namespace deepref
