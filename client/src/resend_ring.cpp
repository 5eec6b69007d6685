#include "resend_ring.hpp"

#include <algorithm>

namespace wirefit {

ResendRing::ResendRing(int state_size, int action_size, std::size_t capacity)
    : state_size_(static_cast<std::size_t>(state_size)),
      action_size_(static_cast<std::size_t>(action_size)),
      record_bytes_(proto::experience_record_size(state_size_, action_size_)),
      capacity_(std::max<std::size_t>(capacity, 1)) {
  slots_.assign(capacity_ * record_bytes_, 0);
}

std::uint64_t ResendRing::store(const ExperienceView& e) {
  const std::uint64_t number = next_++;
  encoded_.clear();
  proto::append_experience_record(encoded_, state_size_, action_size_, e);
  std::copy(encoded_.begin(), encoded_.end(),
            slots_.begin() + static_cast<std::ptrdiff_t>((number % capacity_) * record_bytes_));
  return number;
}

void ResendRing::add_to(proto::ExperienceBatchWriter& writer, std::uint64_t from, std::uint64_t to) const {
  while (from < to) {
    const std::size_t slot = static_cast<std::size_t>(from % capacity_);
    const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(to - from, capacity_ - slot));
    writer.add_encoded(std::span<const std::uint8_t>(slots_).subspan(slot * record_bytes_, n * record_bytes_),
                       static_cast<std::uint16_t>(n));
    from += n;
  }
}

}  // namespace wirefit
