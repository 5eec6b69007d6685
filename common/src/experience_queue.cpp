#include "wirefit/common/experience_queue.hpp"

#include <algorithm>
#include <bit>

namespace wirefit {
namespace {

constexpr std::uint64_t kTerminal = 1, kInvalid = 2, kIrrelevant = 4;

}  // namespace

ExperienceQueue::ExperienceQueue(int state_size, int action_size, std::size_t capacity)
    : state_size_(state_size),
      action_size_(action_size),
      stride_(static_cast<std::size_t>(2 * state_size + action_size + 2)),
      capacity_(std::max<std::size_t>(capacity, 1)),
      words_(new std::atomic<std::uint64_t>[capacity_ * stride_]) {
  for (std::size_t i = 0; i < capacity_ * stride_; ++i) words_[i].store(0, std::memory_order_relaxed);
}

void ExperienceQueue::make_room(std::uint64_t w, std::size_t count) noexcept {
  std::uint64_t r = read_.load(std::memory_order_acquire);
  while (w + count - r > capacity_) {
    // Full: drop the oldest. If the consumer took it meanwhile the CAS fails,
    // reloads r, and there may be room anyway.
    if (read_.compare_exchange_strong(r, r + 1, std::memory_order_acq_rel)) {
      dropped_.fetch_add(1, std::memory_order_relaxed);
      ++r;
    }
  }
}

void ExperienceQueue::push(const ExperienceView& e) noexcept {
  const std::uint64_t w = write_.load(std::memory_order_relaxed);
  make_room(w, 1);
  write_slot(w, e);
  write_.store(w + 1, std::memory_order_release);
}

void ExperienceQueue::push_all(std::span<const ExperienceView> batch) noexcept {
  if (batch.size() > capacity_) {
    for (const ExperienceView& e : batch) push(e);
    return;
  }
  const std::uint64_t w = write_.load(std::memory_order_relaxed);
  make_room(w, batch.size());
  for (std::size_t i = 0; i < batch.size(); ++i) write_slot(w + i, batch[i]);
  write_.store(w + batch.size(), std::memory_order_release);  // published together
}

void ExperienceQueue::write_slot(std::uint64_t w, const ExperienceView& e) noexcept {
  std::atomic<std::uint64_t>* slot = &words_[(w % capacity_) * stride_];
  auto put = [&slot](double v) { (slot++)->store(std::bit_cast<std::uint64_t>(v), std::memory_order_relaxed); };
  for (int i = 0; i < state_size_; ++i) put(e.state[i]);
  for (int i = 0; i < action_size_; ++i) put(e.action[i]);
  for (int i = 0; i < state_size_; ++i) put(e.terminal || e.next_state.empty() ? 0.0 : e.next_state[i]);
  put(e.reward);
  slot->store((e.terminal ? kTerminal : 0) | (e.invalid ? kInvalid : 0) |
                  (e.irrelevant ? kIrrelevant : 0),
              std::memory_order_relaxed);
}

bool ExperienceQueue::pop(ExperienceRecord& out) noexcept {
  for (;;) {
    std::uint64_t r = read_.load(std::memory_order_acquire);
    const std::uint64_t w = write_.load(std::memory_order_acquire);
    if (r == w) return false;
    const std::atomic<std::uint64_t>* slot = &words_[(r % capacity_) * stride_];
    auto get = [&slot]() { return std::bit_cast<double>((slot++)->load(std::memory_order_relaxed)); };
    for (auto& v : out.state) v = get();
    for (auto& v : out.action) v = get();
    for (auto& v : out.next_state) v = get();
    out.reward = get();
    const std::uint64_t flags = slot->load(std::memory_order_relaxed);
    out.terminal = (flags & kTerminal) != 0;
    out.invalid = (flags & kInvalid) != 0;
    out.irrelevant = (flags & kIrrelevant) != 0;
    // Claim the slot; failure means the producer dropped it while we copied.
    if (read_.compare_exchange_strong(r, r + 1, std::memory_order_acq_rel)) return true;
  }
}

}  // namespace wirefit
