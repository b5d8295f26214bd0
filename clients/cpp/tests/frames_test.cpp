// The frame parser and stream state on synthetic bytes (no server).
#include <curl/curl.h>

#include <array>
#include <cstdint>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "cleave/client.hpp"
#include "cleave/frames.hpp"
#include "check.hpp"

using cleave::Frame;
using cleave::FrameError;
using cleave::FrameKind;
using cleave::FrameParser;
using cleave::json;
using cleave::StreamError;
using cleave::StreamState;
using Bytes = std::vector<std::uint8_t>;

namespace {

void putU32(Bytes& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
}

// One frame, as service/cleave/api/frames.py encodes it.
Bytes frame(const char* kind, const std::string& meta, const Bytes& binary = {}) {
  Bytes out(kind, kind + 4);
  putU32(out, static_cast<std::uint32_t>(meta.size()));
  putU32(out, static_cast<std::uint32_t>(binary.size()));
  out.insert(out.end(), meta.begin(), meta.end());
  out.insert(out.end(), binary.begin(), binary.end());
  return out;
}

Bytes glb(std::size_t n, std::uint8_t seed) {
  Bytes out(n);
  for (std::size_t i = 0; i < n; ++i) out[i] = static_cast<std::uint8_t>(seed + i * 7);
  return out;
}

// A whole stream: HEAD, three FRAGs (one with an empty binary part), TAIL.
Bytes sampleStream() {
  Bytes out;
  auto add = [&](const Bytes& f) { out.insert(out.end(), f.begin(), f.end()); };
  add(frame("HEAD", R"({"cells":3,"result":"res_1","schema":"cleave.fragments","version":1})"));
  add(frame("FRAG", R"({"cell":0,"id":"frg_a","volume":0.5})", glb(100, 1)));
  add(frame("FRAG", R"({"cell":null,"id":"frg_b","volume":0.25})", glb(1, 2)));
  add(frame("FRAG", R"({"cell":2,"id":"frg_c","volume":0.125})"));
  add(frame("TAIL", R"({"fragments":3,"status":"ok"})"));
  return out;
}

std::vector<Frame> drain(FrameParser& parser) {
  std::vector<Frame> out;
  while (auto f = parser.next()) out.push_back(std::move(*f));
  return out;
}

void checkSample(const std::vector<Frame>& frames) {
  CHECK_EQ(frames.size(), 5u);
  CHECK(frames[0].kind == FrameKind::Head);
  CHECK_EQ(frames[0].meta.at("result").get<std::string>(), "res_1");
  CHECK(frames[1].kind == FrameKind::Frag);
  CHECK_EQ(frames[1].meta.at("id").get<std::string>(), "frg_a");
  CHECK(frames[1].binary == glb(100, 1));
  CHECK(frames[2].binary == glb(1, 2));
  CHECK(frames[3].binary.empty());
  CHECK(frames[4].kind == FrameKind::Tail);
  CHECK(frames[4].binary.empty());
}

}  // namespace

TEST(whole_stream_in_one_feed) {
  Bytes data = sampleStream();
  FrameParser parser;
  parser.feed(data.data(), data.size());
  CHECK_EQ(parser.ready(), 5u);
  CHECK_EQ(parser.pending(), 0u);
  CHECK_EQ(parser.consumed(), data.size());
  checkSample(drain(parser));
  CHECK(!parser.next().has_value());
}

TEST(split_at_every_byte_boundary) {
  Bytes data = sampleStream();
  for (std::size_t cut = 0; cut <= data.size(); ++cut) {
    FrameParser parser;
    parser.feed(data.data(), cut);
    std::vector<Frame> frames = drain(parser);
    parser.feed(data.data() + cut, data.size() - cut);
    for (auto& f : drain(parser)) frames.push_back(std::move(f));
    checkSample(frames);
    CHECK_EQ(parser.pending(), 0u);
  }
}

TEST(split_at_every_pair_of_boundaries) {
  Bytes data = sampleStream();
  for (std::size_t a = 0; a <= data.size(); a += 3) {
    for (std::size_t b = a; b <= data.size(); b += 5) {
      FrameParser parser;
      parser.feed(data.data(), a);
      parser.feed(data.data() + a, b - a);
      parser.feed(data.data() + b, data.size() - b);
      checkSample(drain(parser));
    }
  }
}

TEST(one_byte_at_a_time_frames_appear_as_soon_as_complete) {
  Bytes data = sampleStream();
  FrameParser parser;
  std::vector<Frame> frames;
  Bytes head = frame("HEAD", R"({"cells":3,"result":"res_1","schema":"cleave.fragments","version":1})");
  for (std::size_t i = 0; i < data.size(); ++i) {
    parser.feed(&data[i], 1);
    if (i + 1 < head.size()) CHECK_EQ(parser.ready(), 0u);
    if (i + 1 == head.size()) CHECK_EQ(parser.ready(), 1u);
    for (auto& f : drain(parser)) frames.push_back(std::move(f));
    CHECK_EQ(parser.consumed(), i + 1);
  }
  checkSample(frames);
}

TEST(random_chunks) {
  Bytes data = sampleStream();
  std::mt19937 rng(7);
  for (int round = 0; round < 200; ++round) {
    FrameParser parser;
    std::vector<Frame> frames;
    std::size_t at = 0;
    while (at < data.size()) {
      std::size_t n = std::min<std::size_t>(data.size() - at, rng() % 40);
      parser.feed(data.data() + at, n);
      at += n;
      for (auto& f : drain(parser)) frames.push_back(std::move(f));
    }
    checkSample(frames);
  }
}

TEST(pending_counts_a_partial_frame) {
  Bytes data = frame("FRAG", R"({"id":"x"})", glb(10, 0));
  FrameParser parser;
  parser.feed(data.data(), 5);
  CHECK_EQ(parser.pending(), 5u);
  parser.feed(data.data() + 5, 15);
  CHECK_EQ(parser.pending(), 20u);
  parser.feed(data.data() + 20, data.size() - 20);
  CHECK_EQ(parser.pending(), 0u);
  CHECK_EQ(parser.ready(), 1u);
}

TEST(truncated_stream_is_a_stream_error) {
  Bytes data = sampleStream();
  for (std::size_t cut : {std::size_t{0}, std::size_t{5}, std::size_t{12}, data.size() - 40,
                          data.size() - 1}) {
    FrameParser parser;
    StreamState state;
    parser.feed(data.data(), cut);
    while (auto f = parser.next()) state.accept(std::move(*f));
    CHECK(!state.complete());
    CHECK_THROWS(state.finish(parser), StreamError);
  }
  // Cut exactly at a frame boundary (before TAIL): no partial frame, but still no TAIL.
  Bytes tail = frame("TAIL", R"({"fragments":3,"status":"ok"})");
  FrameParser parser;
  StreamState state;
  parser.feed(data.data(), data.size() - tail.size());
  CHECK_EQ(parser.pending(), 0u);
  while (auto f = parser.next()) state.accept(std::move(*f));
  CHECK_EQ(state.fragments(), 3u);
  CHECK_THROWS(state.finish(parser), StreamError);
}

TEST(complete_stream_finishes) {
  Bytes data = sampleStream();
  FrameParser parser;
  StreamState state;
  parser.feed(data.data(), data.size());
  std::vector<cleave::Fragment> fragments;
  while (auto f = parser.next()) {
    if (auto fragment = state.accept(std::move(*f))) fragments.push_back(std::move(*fragment));
  }
  state.finish(parser);
  CHECK(state.complete());
  CHECK_EQ(state.resultId(), "res_1");
  CHECK_EQ(state.header().at("cells").get<int>(), 3);
  CHECK_EQ(state.trailer().at("fragments").get<int>(), 3);
  CHECK_EQ(fragments.size(), 3u);
  CHECK_EQ(fragments[0].id(), "frg_a");
  CHECK(fragments[0].cell() == 0);
  CHECK(!fragments[1].cell().has_value());
  CHECK_EQ(fragments[2].volume(), 0.125);
}

TEST(fragment_exposes_its_compound_shapes_and_mass_properties) {
  const std::string tet =
      R"({"vertices":[[0,0,0],[1,0,0],[0,1,0],[0,0,1]],)"
      R"("triangles":[[0,2,1],[0,1,3],[0,3,2],[1,2,3]]})";
  cleave::Fragment f{json::parse(R"({"id":"frg_a","mass":2.0,"center_of_mass":[1,2,3],)"
                                 R"("inertia_diagonal":[1,2,3],"inertia_orientation":[0,0,0.6,0.8],)"
                                 R"("linear_velocity":[0,-1,0],"angular_velocity":[0,0,2],)"
                                 R"("hulls":[)" + tet + "," + tet + "]}"),
                     {}};
  CHECK_EQ(f.mass(), 2.0);
  CHECK(f.centerOfMass() == (std::array<double, 3>{1, 2, 3}));
  CHECK(f.inertiaDiagonal() == (std::array<double, 3>{1, 2, 3}));
  CHECK(f.inertiaOrientation() == (std::array<double, 4>{0, 0, 0.6, 0.8}));
  CHECK(f.linearVelocity() == (std::array<double, 3>{0, -1, 0}));
  CHECK(f.angularVelocity() == (std::array<double, 3>{0, 0, 2}));
  auto shapes = f.shapes();
  CHECK_EQ(shapes.size(), 2u);  // any number of convex pieces
  CHECK_EQ(shapes[0].vertices.size(), 4u);
  CHECK(shapes[0].vertices[1] == (std::array<double, 3>{1, 0, 0}));
  CHECK(shapes[1].triangles[3] == (std::array<std::uint32_t, 3>{1, 2, 3}));

  cleave::Fragment bad{json::parse(R"({"hulls":[{"vertices":[[0,0,0]],"triangles":[[0,1,2]]}]})"), {}};
  CHECK_THROWS(bad.shapes(), StreamError);
  CHECK_THROWS(bad.centerOfMass(), StreamError);
  cleave::Fragment none{json::parse(R"({"id":"x"})"), {}};
  CHECK(none.shapes().empty());
}

TEST(fail_frame_raises_with_the_problem) {
  Bytes data = frame("HEAD", R"({"cells":3,"result":"res_1"})");
  Bytes fail = frame("FAIL",
                     R"({"detail":"the cut failed","status":500,"title":"Fracture failed","type":"urn:cleave:problem:fracture-failed"})");
  data.insert(data.end(), fail.begin(), fail.end());
  FrameParser parser;
  StreamState state;
  parser.feed(data.data(), data.size());
  state.accept(*parser.next());
  auto failed = parser.next();
  CHECK(failed.has_value());
  CHECK(failed->kind == FrameKind::Fail);
  try {
    state.accept(std::move(*failed));
    CHECK(!"accept(FAIL) did not throw");
  } catch (const StreamError& err) {
    CHECK_EQ(err.problem().at("type").get<std::string>(), "urn:cleave:problem:fracture-failed");
    CHECK(std::string(err.what()).find("the cut failed") != std::string::npos);
  }
}

TEST(bad_kind_is_a_frame_error_and_sticks) {
  Bytes data = frame("HEAD", "{}");
  std::memcpy(data.data(), "HTTP", 4);
  FrameParser parser;
  parser.feed(data.data(), 11);  // not yet a whole prefix: nothing to judge
  CHECK(!parser.failed());
  CHECK_THROWS(parser.feed(data.data() + 11, 1), FrameError);
  CHECK(parser.failed());
  Bytes good = frame("HEAD", "{}");
  CHECK_THROWS(parser.feed(good.data(), good.size()), FrameError);
  // Lower case is not a kind either.
  Bytes lower = frame("frag", "{}");
  FrameParser other;
  CHECK_THROWS(other.feed(lower.data(), lower.size()), FrameError);
}

TEST(frame_error_is_a_stream_error) {
  Bytes data = frame("NOPE", "{}");
  FrameParser parser;
  CHECK_THROWS(parser.feed(data.data(), data.size()), StreamError);
}

TEST(oversized_lengths_are_refused_before_allocating) {
  // The default JSON bound is the service's, 64 MiB.
  Bytes prefix(reinterpret_cast<const std::uint8_t*>("FRAG"), reinterpret_cast<const std::uint8_t*>("FRAG") + 4);
  putU32(prefix, FrameParser::kDefaultMaxJson + 1);
  putU32(prefix, 0);
  FrameParser parser;
  CHECK_THROWS(parser.feed(prefix.data(), prefix.size()), FrameError);

  Bytes huge(reinterpret_cast<const std::uint8_t*>("FRAG"), reinterpret_cast<const std::uint8_t*>("FRAG") + 4);
  putU32(huge, 2);
  putU32(huge, 0xFFFFFFFFu);
  FrameParser other;
  CHECK_THROWS(other.feed(huge.data(), huge.size()), FrameError);

  // Custom limits.
  Bytes data = frame("FRAG", R"({"id":"x"})", glb(64, 0));
  FrameParser strict(1024, 63);
  CHECK_THROWS(strict.feed(data.data(), data.size()), FrameError);
  FrameParser enough(1024, 64);
  enough.feed(data.data(), data.size());
  CHECK_EQ(enough.ready(), 1u);

  // A large but allowed length only costs what has arrived.
  Bytes big(reinterpret_cast<const std::uint8_t*>("FRAG"), reinterpret_cast<const std::uint8_t*>("FRAG") + 4);
  putU32(big, 2);
  putU32(big, 512u * 1024u * 1024u);
  FrameParser lazy;
  lazy.feed(big.data(), big.size());
  CHECK_EQ(lazy.pending(), 12u);
  CHECK_EQ(lazy.ready(), 0u);
}

TEST(json_part_must_be_an_object) {
  for (const char* bad : {"", "[1,2]", "{\"id\":", "\"text\"", "nul"}) {
    Bytes data = frame("HEAD", bad);
    FrameParser parser;
    CHECK_THROWS(parser.feed(data.data(), data.size()), FrameError);
  }
}

TEST(frame_order_is_checked) {
  {
    StreamState state;
    CHECK_THROWS(state.accept(Frame{FrameKind::Frag, json{{"id", "x"}}, {}}), StreamError);
  }
  {
    StreamState state;
    state.accept(Frame{FrameKind::Head, json{{"result", "r"}}, {}});
    CHECK_THROWS(state.accept(Frame{FrameKind::Head, json::object(), {}}), StreamError);
  }
  {
    StreamState state;
    state.accept(Frame{FrameKind::Head, json{{"result", "r"}}, {}});
    state.accept(Frame{FrameKind::Tail, json{{"fragments", 0}}, {}});
    CHECK(state.complete());
    CHECK_THROWS(state.accept(Frame{FrameKind::Frag, json{{"id", "x"}}, {}}), StreamError);
  }
}

TEST(kind_names) {
  CHECK_EQ(std::string(cleave::toString(FrameKind::Head)), "HEAD");
  CHECK_EQ(std::string(cleave::toString(FrameKind::Frag)), "FRAG");
  CHECK_EQ(std::string(cleave::toString(FrameKind::Tail)), "TAIL");
  CHECK_EQ(std::string(cleave::toString(FrameKind::Fail)), "FAIL");
}

TEST(api_error_carries_the_problem) {
  cleave::ApiError err(503,
                       json{{"type", "urn:cleave:problem:overloaded"},
                            {"title", "Busy"},
                            {"detail", "try later"},
                            {"status", 503}},
                       {{"retry-after", "2.5"}});
  CHECK_EQ(err.status(), 503);
  CHECK_EQ(err.type(), "urn:cleave:problem:overloaded");
  CHECK_EQ(err.slug(), "overloaded");
  CHECK_EQ(err.title(), "Busy");
  CHECK_EQ(err.detail(), "try later");
  CHECK(err.retryAfter() == 2.5);
  CHECK_EQ(std::string(err.what()), "503 Busy: try later");
  const std::runtime_error& base = err;  // catchable as std::runtime_error
  CHECK(base.what() != nullptr);
  cleave::ApiError bare(404, json::object());
  CHECK_EQ(bare.type(), "about:blank");
  CHECK(!bare.retryAfter().has_value());
}

TEST(headers_match_the_runtime_libcurl_release) {
  // The headers come from libcurl4-openssl-dev (fetch-deps.sh); the library is the
  // system's libcurl.so.4: both must be the same upstream release.
  const curl_version_info_data* info = curl_version_info(CURLVERSION_NOW);
  CHECK_EQ(info->version_num >> 8, static_cast<unsigned>(LIBCURL_VERSION_NUM) >> 8);
}

int main(int argc, char** argv) { return cleave_test::runAll(argc > 1 ? argv[1] : ""); }
