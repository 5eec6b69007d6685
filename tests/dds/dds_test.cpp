// The DDS type, QoS, addresses and link (PROTOCOL.md §9) against Cyclone DDS on
// loopback (deploy/cyclonedds-loopback.xml, set by ctest as CYCLONEDDS_URI).
// Every wait is bounded; every test uses a partition of its own (its process
// id), so tests running at once do not hear each other.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstring>
#include <mutex>
#include <thread>
#include <string>
#include <vector>

#include "wirefit.h"
#include "wirefit/dds/qos.hpp"
#include "wirefit/link/link.hpp"
#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/post.hpp>
#include "../support/eventually.hpp"

namespace wirefit::dds {
namespace {

constexpr dds_duration_t kWait = DDS_SECS(30);  // an upper bound, not a timing expectation

std::string own_partition(const char* test) { return std::string(test) + "-" + std::to_string(::getpid()); }

// A participant with one publisher and one subscriber in a partition.
struct Node {
  explicit Node(const std::string& partition, std::uint32_t domain = 0) {
    participant = dds_create_participant(domain, nullptr, nullptr);
    EXPECT_GT(participant, 0) << dds_strretcode(participant);
    const Qos p = partition_qos(partition);
    publisher = dds_create_publisher(participant, p.get(), nullptr);
    subscriber = dds_create_subscriber(participant, p.get(), nullptr);
  }
  ~Node() { dds_delete(participant); }
  dds_entity_t topic(const dds_topic_descriptor_t* type, const char* name, const Qos& qos) const {
    return dds_create_topic(participant, type, name, qos.get(), nullptr);
  }
  dds_entity_t participant = 0, publisher = 0, subscriber = 0;
};

// Wait until `reader` has data (or the bound passes); true when it has.
bool wait_for_data(dds_entity_t participant, dds_entity_t reader) {
  const dds_entity_t ws = dds_create_waitset(participant);
  const dds_entity_t rc = dds_create_readcondition(reader, DDS_ANY_STATE);
  dds_waitset_attach(ws, rc, 0);
  const dds_return_t n = dds_waitset_wait(ws, nullptr, 0, kWait);
  dds_delete(rc);
  dds_delete(ws);
  return n > 0;
}

// Wait until `writer` is matched by `count` readers.
bool wait_for_readers(dds_entity_t participant, dds_entity_t writer, std::uint32_t count) {
  dds_set_status_mask(writer, DDS_PUBLICATION_MATCHED_STATUS);
  const dds_entity_t ws = dds_create_waitset(participant);
  dds_waitset_attach(ws, writer, 0);
  const dds_time_t until = dds_time() + kWait;
  bool matched = false;
  while (!matched && dds_time() < until) {
    dds_publication_matched_status_t st{};
    dds_get_publication_matched_status(writer, &st);
    matched = st.current_count >= count;
    if (!matched) dds_waitset_wait_until(ws, nullptr, 0, until);
  }
  dds_delete(ws);
  return matched;
}

void fill(dds_sequence_octet& seq, const std::vector<std::uint8_t>& bytes) {
  seq._buffer = const_cast<std::uint8_t*>(bytes.data());
  seq._length = seq._maximum = static_cast<std::uint32_t>(bytes.size());
  seq._release = false;
}

std::vector<std::uint8_t> bytes_of(const dds_sequence_octet& seq) {
  return {seq._buffer, seq._buffer + seq._length};
}

// The loopback configuration allows the participants a multi-process test
// needs: 16 processes hold one each at once (Cyclone DDS's default of
// automatic participant indices allows about 10 on loopback: the same file
// without MaxAutoParticipantIndex lets 9 of the 16 have one).
TEST(DdsConfiguration, SixteenProcessesHoldAParticipantEachAtOnce) {
  constexpr int kProcesses = 16;
  int ready[2], done[2];
  ASSERT_EQ(::pipe(ready), 0);
  ASSERT_EQ(::pipe(done), 0);
  std::vector<pid_t> children;
  for (int i = 0; i < kProcesses; ++i) {
    const pid_t child = ::fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      const dds_entity_t participant = dds_create_participant(0, nullptr, nullptr);
      const char c = participant > 0 ? 0 : 1;
      (void)!::write(ready[1], &c, 1);
      char d = 0;
      (void)!::read(done[0], &d, 1);  // hold it until every process has one
      if (participant > 0) dds_delete(participant);
      ::_exit(c);
    }
    children.push_back(child);
  }
  int created = 0;
  for (int i = 0; i < kProcesses; ++i) {
    char c = 1;
    ASSERT_EQ(::read(ready[0], &c, 1), 1);
    created += c == 0 ? 1 : 0;
  }
  for (int i = 0; i < kProcesses; ++i) (void)!::write(done[1], "x", 1);
  for (const pid_t child : children) {
    int status = -1;
    ASSERT_EQ(::waitpid(child, &status, 0), child);
  }
  EXPECT_EQ(created, kProcesses);
}


dds_entity_t datagram_topic(const Node& node) {
  return node.topic(&wirefit_dds_Datagram_desc, kDatagramTopic, datagram_qos(64));
}

// Datagrams: best-effort and volatile, so a reader gets what is written
// after it matched, in order, and nothing from before it existed; a reader
// in another partition gets nothing, and a writer's own participant does not
// hear it back.
TEST(DdsQos, DatagramsArriveInOrderOnlyAfterTheReaderExistsAndOnlyInTheirPartition) {
  const std::string partition = own_partition("datagrams");
  Node client(partition), server(partition), elsewhere(partition + "-other");
  const dds_entity_t writer = dds_create_writer(client.publisher, datagram_topic(client), datagram_qos(64).get(), nullptr);
  const dds_entity_t own = dds_create_reader(client.subscriber, datagram_topic(client), datagram_qos(64).get(), nullptr);
  ASSERT_GT(writer, 0);
  std::vector<std::uint8_t> early(10, 9);
  wirefit_dds_Datagram d{};
  d.to = 0;
  d.from = 5;
  fill(d.bytes, early);
  ASSERT_EQ(dds_write(writer, &d), DDS_RETCODE_OK);  // before any reader of another participant: not kept

  const dds_entity_t reader = dds_create_reader(server.subscriber, datagram_topic(server), datagram_qos(64).get(), nullptr);
  const dds_entity_t other = dds_create_reader(elsewhere.subscriber, datagram_topic(elsewhere), datagram_qos(64).get(), nullptr);
  ASSERT_GT(reader, 0);
  ASSERT_GT(other, 0);
  ASSERT_TRUE(wait_for_readers(client.participant, writer, 1));
  std::vector<std::vector<std::uint8_t>> sent;
  for (std::uint32_t i = 1; i <= 5; ++i) {
    sent.emplace_back(100 * i, static_cast<std::uint8_t>(i));
    d.to = i;  // as many destinations (instances) as datagrams
    fill(d.bytes, sent.back());
    ASSERT_EQ(dds_write(writer, &d), DDS_RETCODE_OK);
  }
  std::vector<std::uint32_t> order;
  while (order.size() < 5 && wait_for_data(server.participant, reader)) {
    void* samples[8] = {};
    dds_sample_info_t infos[8];
    const dds_return_t n = dds_take(reader, samples, infos, 8, 8);
    for (dds_return_t i = 0; i < n; ++i) {
      if (!infos[i].valid_data) continue;
      const auto* got = static_cast<const wirefit_dds_Datagram*>(samples[i]);
      order.push_back(got->to);
      EXPECT_EQ(got->from, 5u);
      EXPECT_EQ(bytes_of(got->bytes), sent.at(got->to - 1));
    }
    if (n > 0) dds_return_loan(reader, samples, n);
  }
  EXPECT_EQ(order, (std::vector<std::uint32_t>{1, 2, 3, 4, 5}));
  void* samples[8] = {};
  dds_sample_info_t infos[8];
  EXPECT_EQ(dds_take(other, samples, infos, 8, 8), 0) << "another partition heard it";
  EXPECT_EQ(dds_take(own, samples, infos, 8, 8), 0) << "the writer's own participant heard it";
}

// The bound of the IDL: a writer refuses a datagram beyond a UDP payload and sends nothing.
TEST(DdsTypes, ADatagramBeyondItsBoundIsRefused) {
  Node node(own_partition("bounds"));
  const dds_entity_t writer = dds_create_writer(node.publisher, datagram_topic(node), datagram_qos(4).get(), nullptr);
  ASSERT_GT(writer, 0);
  std::vector<std::uint8_t> too_long(wirefit_dds_kMaxDatagramBytes + 1, 0), longest(wirefit_dds_kMaxDatagramBytes, 0);
  wirefit_dds_Datagram d{};
  fill(d.bytes, too_long);
  EXPECT_LT(dds_write(writer, &d), 0);
  fill(d.bytes, longest);
  EXPECT_EQ(dds_write(writer, &d), DDS_RETCODE_OK);
}

// The link over DDS: a broadcast reaches every peer of the partition and an
// answer to its sender reaches that peer only; a peer is told when another
// can hear it; a datagram beyond the bound is refused.
TEST(DdsLink, BroadcastsReachEveryPeerAndAnswersOnlyTheirSender) {
  const std::string url = "dds://0/" + own_partition("link");
  struct Peer {
    explicit Peer(const std::string& url) : link(link::make_dds_link(io, url)) {
      link->start(0, [this](std::span<const std::uint8_t> b, const link::Address& from, bool) {
        std::lock_guard lock(mutex);
        got.emplace_back(b.begin(), b.end());
        last = from;
      }, [this] { std::lock_guard lock(mutex); ++joined; });
      thread = std::thread([this] { io.run(); });
    }
    ~Peer() {
      io.stop();
      thread.join();
      link->stop();
    }
    std::size_t count() { std::lock_guard lock(mutex); return got.size(); }
    boost::asio::io_context io;
    boost::asio::executor_work_guard<boost::asio::io_context::executor_type> work = boost::asio::make_work_guard(io);
    std::unique_ptr<link::Link> link;
    std::mutex mutex;
    std::vector<std::vector<std::uint8_t>> got;
    link::Address last;
    int joined = 0;
    std::thread thread;
  };
  Peer a(url), b(url), c(url);
  ASSERT_TRUE(testing::eventually(std::chrono::seconds(30), [&] {
    std::lock_guard lock(a.mutex);
    return a.joined >= 1;
  })) << "a is told that others hear it";
  const std::vector<std::uint8_t> hello{1, 2, 3};
  // Until both have matched a's writer a broadcast may reach one: send until both have one.
  ASSERT_TRUE(testing::eventually(std::chrono::seconds(30), [&] {
    boost::asio::post(a.io, [&] { a.link->send(hello, a.link->broadcast()); });
    return b.count() > 0 && c.count() > 0;
  }));
  link::Address to_a;
  {
    std::lock_guard lock(b.mutex);
    EXPECT_EQ(b.got.front(), hello);
    to_a = b.last;
  }
  const std::size_t a_before = a.count();
  const std::vector<std::uint8_t> answer(3000, 7);
  ASSERT_TRUE(testing::eventually(std::chrono::seconds(30), [&] {
    boost::asio::post(b.io, [&] { b.link->send(answer, to_a); });
    return a.count() > a_before;
  }));
  {
    std::lock_guard lock(a.mutex);
    EXPECT_EQ(a.got.back(), answer);
  }
  {
    std::lock_guard lock(c.mutex);
    EXPECT_EQ(std::count(c.got.begin(), c.got.end(), answer), 0) << "an answer to a reached c";
  }
  std::vector<std::uint8_t> too_long(wirefit_dds_kMaxDatagramBytes + 1, 0);
  EXPECT_FALSE(b.link->send(too_long, to_a));
  EXPECT_EQ(a.link->name(), url);
  EXPECT_THROW(link::make_dds_link(a.io, "dds://999/x"), std::invalid_argument);
}

}  // namespace
}  // namespace wirefit::dds
