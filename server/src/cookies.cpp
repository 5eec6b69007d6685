#include "cookies.hpp"

#include <algorithm>

namespace wirefit::server {

std::array<std::uint8_t, 19> source_bytes(const link::Address& from) noexcept {
  std::array<std::uint8_t, 19> out{};
  out[0] = from.link;
  std::copy(from.bytes.begin(), from.bytes.end(), out.begin() + 1);
  return out;
}

proto::Cookie Cookies::of(const proto::Key& secret, const link::Address& from, std::uint32_t session,
                          std::uint32_t sender) const {
  std::array<std::uint8_t, 19 + 4 + 4> in{};
  const auto source = source_bytes(from);
  std::copy(source.begin(), source.end(), in.begin());
  for (int i = 0; i < 4; ++i) {
    in[static_cast<std::size_t>(19 + i)] = static_cast<std::uint8_t>(session >> (8 * i));
    in[static_cast<std::size_t>(23 + i)] = static_cast<std::uint8_t>(sender >> (8 * i));
  }
  return proto::cookie_of(in, secret);
}

proto::Cookie Cookies::issue(const link::Address& from, std::uint32_t session, std::uint32_t sender) const {
  return of(secrets_[0], from, session, sender);
}

bool Cookies::valid(const proto::Cookie& cookie, const link::Address& from, std::uint32_t session,
                    std::uint32_t sender) const {
  return cookie == of(secrets_[0], from, session, sender) || cookie == of(secrets_[1], from, session, sender);
}

void Cookies::rotate(std::int64_t now_ns) {
  if (now_ns - rotated_ns_ <= std::int64_t{120'000'000'000}) return;
  secrets_[1] = secrets_[0];
  secrets_[0] = proto::random_key();
  rotated_ns_ = now_ns;
}

}  // namespace wirefit::server
