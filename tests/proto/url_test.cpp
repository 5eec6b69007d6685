// Link addresses (wirefit/link/url.hpp): each scheme parsed in one place, the rest refused with a
// reason and nothing changed.

#include "wirefit/link/url.hpp"

#include <gtest/gtest.h>

namespace wirefit::link {
namespace {

TEST(LinkUrl, EachSchemeIsParsedAndWrittenBackTheSame) {
  Url u;
  ASSERT_EQ(parse_url("udp://10.0.0.5:7700", u), "");
  EXPECT_EQ(u.scheme, Scheme::udp);
  EXPECT_EQ(u.host, "10.0.0.5");
  EXPECT_EQ(u.port, 7700);
  EXPECT_EQ(u.text(), "udp://10.0.0.5:7700");
  ASSERT_EQ(parse_url("udp://localhost:0", u), "");
  EXPECT_EQ(u.text(), "udp://127.0.0.1:0");
  ASSERT_EQ(parse_url("dds://232/robots.floor-2_a", u), "");
  EXPECT_EQ(u.scheme, Scheme::dds);
  EXPECT_EQ(u.domain, 232u);
  EXPECT_EQ(u.partition, "robots.floor-2_a");
  EXPECT_EQ(u.text(), "dds://232/robots.floor-2_a");
  ASSERT_EQ(parse_url("mem://bus", u), "");
  EXPECT_EQ(u.scheme, Scheme::mem);
  EXPECT_EQ(u.bus, "bus");
  EXPECT_EQ(u.text(), "mem://bus");
}

TEST(LinkUrl, AnImpliedSchemeIsTakenOnlyWithoutOne) {
  Url u;
  EXPECT_NE(parse_url("127.0.0.1:7700", u).find("is not SCHEME://ADDRESS"), std::string::npos);
  ASSERT_EQ(parse_url("127.0.0.1:7700", u, Scheme::udp), "");
  EXPECT_EQ(u.text(), "udp://127.0.0.1:7700");
  ASSERT_EQ(parse_url("7/lab", u, Scheme::dds), "");
  EXPECT_EQ(u.text(), "dds://7/lab");
  ASSERT_EQ(parse_url("dds://8/lab", u, Scheme::udp), "") << "a scheme given wins over the implied one";
  EXPECT_EQ(u.text(), "dds://8/lab");
}

TEST(LinkUrl, BadAddressesAreRefusedWithTheReasonAndChangeNothing) {
  Url u;
  ASSERT_EQ(parse_url("dds://0/lab", u), "");
  const Url before = u;
  const std::pair<const char*, const char*> cases[] = {
      {"udp://0/lab", "is not HOST:PORT"},     {"udp://127.0.0.1", "is not HOST:PORT"},
      {"udp://127.0.0.1:65536", "port"},       {"dds://0", "is not dds://DOMAIN/PARTITION"},
      {"dds://0/", "partition"},               {"dds:///lab", "domain"},
      {"dds://233/lab", "domain 0..232"},      {"dds://x/lab", "domain"},
      {"dds://-1/lab", "domain"},              {"dds://0/a*b", "partition"},
      {"dds://0/a/b", "partition"},            {"tcp://127.0.0.1:7700", "unknown scheme 'tcp'"},
      {"mem://", "names no bus"},              {"", "is not SCHEME://ADDRESS"},
  };
  for (const auto& [text, reason] : cases) {
    const std::string problem = parse_url(text, u);
    EXPECT_NE(problem.find(reason), std::string::npos) << text << ": " << problem;
    EXPECT_EQ(u, before) << text << " changed the address";
  }
  EXPECT_NE(parse_url("dds://0/" + std::string(65, 'p'), u), "");
  EXPECT_EQ(parse_url("dds://0/" + std::string(64, 'p'), u), "");
}

TEST(LinkUrl, ListsAreCommaSeparatedWithoutEmptyEntries) {
  std::vector<Url> urls;
  ASSERT_EQ(parse_url_list("udp://127.0.0.1:7700,dds://0/lab,127.0.0.1:7701", urls, Scheme::udp), "");
  ASSERT_EQ(urls.size(), 3u);
  EXPECT_EQ(urls[0].text(), "udp://127.0.0.1:7700");
  EXPECT_EQ(urls[1].text(), "dds://0/lab");
  EXPECT_EQ(urls[2].text(), "udp://127.0.0.1:7701");
  const std::vector<Url> before = urls;
  EXPECT_EQ(parse_url_list("", urls), "no address given");
  EXPECT_EQ(parse_url_list("udp://127.0.0.1:7700,", urls), "an empty address in the list");
  EXPECT_EQ(parse_url_list(",udp://127.0.0.1:7700", urls), "an empty address in the list");
  EXPECT_NE(parse_url_list("udp://127.0.0.1:7700,dds://999/x", urls), "");
  EXPECT_EQ(urls, before);
}

}  // namespace
}  // namespace wirefit::link
