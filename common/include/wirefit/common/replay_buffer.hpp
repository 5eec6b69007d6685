#pragma once
/// @file
/// The experience replay buffer (§2.4, Fig 3.8 step a): bounded, overwriting
/// the oldest experience when full (counted), sampled uniformly.

#include <cstdint>
#include <span>
#include <vector>

#include "wirefit/common/experience.hpp"
#include "wirefit/common/random.hpp"

namespace wirefit {

/// A stored experience, pointing into the buffer.
struct StoredExperience {
  const double* state;
  const double* action;
  const double* next_state;  ///< meaningless when terminal
  double reward;
  bool terminal;
};

/// Fixed-capacity ring of experiences; all memory is allocated at construction.
class ReplayBuffer {
 public:
  ReplayBuffer(int state_size, int action_size, std::uint32_t capacity);

  /// Copy an experience in (sizes are the caller's to check). Overwrites the
  /// oldest when full and counts it. Allocates nothing.
  void add(const ExperienceView& experience) noexcept;

  /// Experience at position `index` (0 = oldest kept), index < size().
  StoredExperience at(std::size_t index) const noexcept;

  /// A uniformly chosen experience; size() must be positive.
  StoredExperience sample(Rng& rng) const noexcept { return at(rng.below(size_)); }

  /// Forget every experience (counters are kept).
  void clear() noexcept { size_ = 0; head_ = 0; }

  std::size_t size() const noexcept { return size_; }
  std::size_t capacity() const noexcept { return capacity_; }
  int state_size() const noexcept { return state_size_; }
  int action_size() const noexcept { return action_size_; }
  /// Experiences ever added.
  std::uint64_t added() const noexcept { return added_; }
  /// Experiences overwritten because the buffer was full.
  std::uint64_t overwritten() const noexcept { return overwritten_; }

 private:
  double* record(std::size_t slot) noexcept { return storage_.data() + slot * stride_; }
  const double* record(std::size_t slot) const noexcept { return storage_.data() + slot * stride_; }

  int state_size_;
  int action_size_;
  std::size_t stride_;      // state, action, next_state, reward, terminal
  std::size_t capacity_;
  std::size_t size_ = 0;
  std::size_t head_ = 0;    // slot of the oldest experience
  std::uint64_t added_ = 0;
  std::uint64_t overwritten_ = 0;
  std::vector<double> storage_;
};

}  // namespace wirefit
