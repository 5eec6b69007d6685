#pragma once
/// @file
/// A bounded single-producer single-consumer queue of experiences that never
/// blocks the producer (the robot's control loop): when it is full the oldest
/// experience is dropped and counted. Slots are stored as relaxed atomic words
/// so that a consumer racing with an overwrite reads a torn copy only in a way
/// it detects (its claim fails) and discards.

#include <atomic>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "wirefit/common/experience.hpp"

namespace wirefit {

/// An owning copy of one experience, sized once.
struct ExperienceRecord {
  ExperienceRecord(int state_size, int action_size)
      : state(static_cast<std::size_t>(state_size)),
        action(static_cast<std::size_t>(action_size)),
        next_state(static_cast<std::size_t>(state_size)) {}
  std::vector<double> state, action, next_state;
  double reward = 0.0;
  bool terminal = false;
  bool invalid = false;
  bool irrelevant = false;

  ExperienceView view() const noexcept {
    return ExperienceView{state, action, next_state, reward, terminal, invalid, irrelevant};
  }
};

class ExperienceQueue {
 public:
  ExperienceQueue(int state_size, int action_size, std::size_t capacity);

  /// Producer: copy in; drops the oldest when full. Sizes must match (the
  /// caller checks). Wait-free, allocation-free.
  void push(const ExperienceView& experience) noexcept;

  /// Producer: copy in several at once; the consumer sees all of them or
  /// none (a vetoed step's two experiences, Eq 5.1 and 5.4, arrive together,
  /// so the think thread's work does not depend on timing). Drops the oldest
  /// when full; a batch larger than the queue is pushed one by one.
  void push_all(std::span<const ExperienceView> batch) noexcept;

  /// Consumer: move the oldest experience into `out`; false when empty.
  /// Lock-free, allocation-free.
  bool pop(ExperienceRecord& out) noexcept;

  std::size_t capacity() const noexcept { return capacity_; }
  std::uint64_t pushed() const noexcept { return write_.load(std::memory_order_relaxed); }
  std::uint64_t dropped() const noexcept { return dropped_.load(std::memory_order_relaxed); }
  /// Experiences waiting (approximate while both sides run).
  std::size_t size() const noexcept {
    return static_cast<std::size_t>(write_.load(std::memory_order_acquire) -
                                    read_.load(std::memory_order_acquire));
  }

 private:
  void make_room(std::uint64_t write, std::size_t count) noexcept;
  void write_slot(std::uint64_t index, const ExperienceView& experience) noexcept;

  int state_size_;
  int action_size_;
  std::size_t stride_;
  std::size_t capacity_;
  std::unique_ptr<std::atomic<std::uint64_t>[]> words_;
  alignas(64) std::atomic<std::uint64_t> write_{0};
  alignas(64) std::atomic<std::uint64_t> read_{0};
  alignas(64) std::atomic<std::uint64_t> dropped_{0};
};

}  // namespace wirefit
