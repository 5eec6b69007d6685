#include "wirefit/common/replay_buffer.hpp"

#include <algorithm>

namespace wirefit {

ReplayBuffer::ReplayBuffer(int state_size, int action_size, std::uint32_t capacity)
    : state_size_(state_size),
      action_size_(action_size),
      stride_(static_cast<std::size_t>(2 * state_size + action_size + 2)),
      capacity_(std::max<std::uint32_t>(capacity, 1)),
      storage_(capacity_ * stride_, 0.0) {}

void ReplayBuffer::add(const ExperienceView& experience) noexcept {
  std::size_t slot = 0;
  if (size_ < capacity_) {
    slot = (head_ + size_) % capacity_;
    ++size_;
  } else {
    slot = head_;  // overwrite the oldest
    head_ = (head_ + 1) % capacity_;
    ++overwritten_;
  }
  double* r = record(slot);
  std::copy_n(experience.state.data(), state_size_, r);
  r += state_size_;
  std::copy_n(experience.action.data(), action_size_, r);
  r += action_size_;
  if (experience.terminal) {
    std::fill_n(r, state_size_, 0.0);
  } else {
    std::copy_n(experience.next_state.data(), state_size_, r);
  }
  r += state_size_;
  r[0] = experience.reward;
  r[1] = experience.terminal ? 1.0 : 0.0;
  ++added_;
}

StoredExperience ReplayBuffer::at(std::size_t index) const noexcept {
  const double* r = record((head_ + index) % capacity_);
  const double* reward = r + 2 * state_size_ + action_size_;
  return StoredExperience{r, r + state_size_, r + state_size_ + action_size_, reward[0],
                          reward[1] != 0.0};
}

}  // namespace wirefit
