// The Cyclone DDS link (PROTOCOL.md §9): one participant in the address's
// domain, one writer and one reader of `wirefit_datagrams` in its partition.
// Cyclone calls the reader's listener on a thread of its own; the samples
// for this peer are copied and posted onto the owner's io_context, at most
// kPendingBytes of them not yet taken (beyond: dropped and counted).
#include <atomic>
#include <cstdio>
#include <stdexcept>
#include <vector>
#include <boost/asio/post.hpp>

#include "wirefit.h"
#include "wirefit/dds/qos.hpp"
#include "wirefit/link/link.hpp"
#include "wirefit/link/url.hpp"

namespace wirefit::link {
namespace {

namespace asio = boost::asio;

constexpr std::size_t kPendingBytes = std::size_t{16} << 20;
constexpr int kReaderDepth = 256;  // samples kept per destination until the listener takes them
constexpr std::uint32_t kTake = 32;

class DdsLink final : public Link {
 public:
  DdsLink(asio::io_context& io, const std::string& url) : io_(io), url_(url) {
    if (std::string problem = parse_url(url, address_); !problem.empty() || address_.scheme != Scheme::dds) {
      if (problem.empty()) problem = "'" + url + "' is not dds://DOMAIN/PARTITION";
      throw std::invalid_argument(problem);
    }
  }
  ~DdsLink() override { stop(); }

  void start(std::uint8_t index, Receive receive, Joined joined) override {
    index_ = index;
    receive_ = std::move(receive);
    joined_ = std::move(joined);
    participant_ = dds_create_participant(address_.domain, nullptr, nullptr);
    check(participant_, "participant");
    const dds::Qos qos = dds::datagram_qos(kReaderDepth);
    const dds_entity_t topic =
        check(dds_create_topic(participant_, &wirefit_dds_Datagram_desc, dds::kDatagramTopic, qos.get(), nullptr),
              "topic");
    const dds::Qos partition = dds::partition_qos(address_.partition);
    const dds_entity_t publisher = check(dds_create_publisher(participant_, partition.get(), nullptr), "publisher");
    const dds_entity_t subscriber = check(dds_create_subscriber(participant_, partition.get(), nullptr), "subscriber");
    dds_listener_t* on_match = dds_create_listener(this);
    dds_lset_publication_matched(on_match, &DdsLink::matched);
    writer_ = dds_create_writer(publisher, topic, qos.get(), on_match);
    dds_delete_listener(on_match);
    check(writer_, "writer");
    dds_listener_t* on_data = dds_create_listener(this);
    dds_lset_data_available(on_data, &DdsLink::available);
    dds_lset_subscription_matched(on_data, &DdsLink::subscribed);
    reader_ = dds_create_reader(subscriber, topic, qos.get(), on_data);
    dds_delete_listener(on_data);
    check(reader_, "reader");
  }

  void stop() override {
    if (participant_ <= 0) return;
    dds_delete(participant_);  // returns once no listener of it runs
    participant_ = 0;
  }

  bool send(std::span<const std::uint8_t> bytes, const Address& to) override {
    if (bytes.size() > wirefit_dds_kMaxDatagramBytes) return false;
    wirefit_dds_Datagram sample{};
    sample.to = peer_id(to);
    sample.from = id_;
    sample.bytes._buffer = const_cast<std::uint8_t*>(bytes.data());
    sample.bytes._length = sample.bytes._maximum = static_cast<std::uint32_t>(bytes.size());
    sample.bytes._release = false;
    return dds_write(writer_, &sample) == DDS_RETCODE_OK;
  }

  bool discovers() const noexcept override { return true; }
  std::string describe(const Address& peer) const override {
    char text[16];
    std::snprintf(text, sizeof text, "%08x", peer_id(peer));
    return "dds " + std::string(text);
  }
  std::string name() const override { return url_; }
  std::uint64_t dropped() const noexcept override { return dropped_.load(std::memory_order_relaxed); }

 private:
  dds_entity_t check(dds_entity_t e, const char* what) {
    if (e > 0) return e;
    const std::string why = std::string("DDS ") + what + " for " + url_ + ": " + dds_strretcode(e);
    stop();
    throw std::runtime_error(why);
  }

  static void matched(dds_entity_t, const dds_publication_matched_status_t status, void* arg) {
    auto* self = static_cast<DdsLink*>(arg);
    if (status.current_count_change > 0) asio::post(self->io_, [self] { self->joined_(); });
  }

  // A peer's writer matched this reader: it can answer now (a broadcast before may have gone
  // unanswered, its answer written before it knew of this reader).
  static void subscribed(dds_entity_t, const dds_subscription_matched_status_t status, void* arg) {
    auto* self = static_cast<DdsLink*>(arg);
    if (status.current_count_change > 0) asio::post(self->io_, [self] { self->joined_(); });
  }

  static void available(dds_entity_t reader, void* arg) { static_cast<DdsLink*>(arg)->take(reader); }

  // On Cyclone's listener thread: take everything, hand on what is for this peer.
  void take(dds_entity_t reader) {
    void* samples[kTake] = {};
    dds_sample_info_t infos[kTake];
    dds_return_t n;
    while ((n = dds_take(reader, samples, infos, kTake, kTake)) > 0) {
      for (dds_return_t i = 0; i < n; ++i) {
        if (!infos[i].valid_data) continue;
        const auto* d = static_cast<const wirefit_dds_Datagram*>(samples[i]);
        if ((d->to != 0 && d->to != id_) || d->from == 0) continue;  // another peer's
        hand_on(d->from, std::span<const std::uint8_t>(d->bytes._buffer, d->bytes._length));
      }
      dds_return_loan(reader, samples, n);
    }
  }

  void hand_on(std::uint32_t from, std::span<const std::uint8_t> bytes) {
    if (pending_.fetch_add(bytes.size()) + bytes.size() > kPendingBytes) {
      pending_.fetch_sub(bytes.size());
      dropped_.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    asio::post(io_, [this, from, copy = std::vector<std::uint8_t>(bytes.begin(), bytes.end())] {
      pending_.fetch_sub(copy.size());
      receive_(copy, peer_address(from, index_), false);
    });
  }

  asio::io_context& io_;
  std::string url_;
  Url address_;  // dds://DOMAIN/PARTITION
  std::uint32_t id_ = random_peer_id();
  std::uint8_t index_ = 0;
  Receive receive_;
  Joined joined_;
  dds_entity_t participant_ = 0, writer_ = 0, reader_ = 0;
  std::atomic<std::size_t> pending_{0};
  std::atomic<std::uint64_t> dropped_{0};
};

}  // namespace

std::unique_ptr<Link> open_dds_link(asio::io_context& io, const std::string& url) {
  return std::make_unique<DdsLink>(io, url);
}

}  // namespace wirefit::link
