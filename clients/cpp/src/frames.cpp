#include "cleave/frames.hpp"

#include <algorithm>
#include <cstring>
#include <utility>

namespace cleave {
namespace {

std::uint32_t u32le(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}

std::optional<FrameKind> kindOf(const std::uint8_t* p) {
  if (std::memcmp(p, "HEAD", 4) == 0) return FrameKind::Head;
  if (std::memcmp(p, "FRAG", 4) == 0) return FrameKind::Frag;
  if (std::memcmp(p, "TAIL", 4) == 0) return FrameKind::Tail;
  if (std::memcmp(p, "FAIL", 4) == 0) return FrameKind::Fail;
  return std::nullopt;
}

std::string printable(const std::uint8_t* p, std::size_t n) {
  static const char* hex = "0123456789abcdef";
  std::string out;
  for (std::size_t i = 0; i < n; ++i) {
    if (p[i] >= 0x20 && p[i] < 0x7f && p[i] != '\\') {
      out += static_cast<char>(p[i]);
    } else {
      out += "\\x";
      out += hex[p[i] >> 4];
      out += hex[p[i] & 15];
    }
  }
  return out;
}

// Reserve at most this much up front: a lying length costs memory only as bytes arrive.
constexpr std::size_t kMaxReserve = 16u * 1024u * 1024u;

}  // namespace

const char* toString(FrameKind kind) noexcept {
  switch (kind) {
    case FrameKind::Head: return "HEAD";
    case FrameKind::Frag: return "FRAG";
    case FrameKind::Tail: return "TAIL";
    case FrameKind::Fail: return "FAIL";
  }
  return "?";
}

FrameParser::FrameParser(std::uint32_t max_json, std::uint32_t max_binary)
    : max_json_(max_json), max_binary_(max_binary) {}

std::size_t FrameParser::pending() const noexcept {
  return in_body_ ? kPrefixSize + json_.size() + binary_.size() : prefix_have_;
}

void FrameParser::fail(const std::string& message) {
  failed_ = true;
  throw FrameError(message);
}

void FrameParser::startFrame() {
  auto kind = kindOf(prefix_);
  if (!kind) {
    fail("not a Cleave fragment stream (frame kind \"" + printable(prefix_, 4) + "\")");
  }
  json_len_ = u32le(prefix_ + 4);
  binary_len_ = u32le(prefix_ + 8);
  if (json_len_ > max_json_ || binary_len_ > max_binary_) {
    fail("bad frame prefix \"" + printable(prefix_, kPrefixSize) + "\": JSON " +
         std::to_string(json_len_) + " bytes, binary " + std::to_string(binary_len_) +
         " bytes (limits " + std::to_string(max_json_) + ", " + std::to_string(max_binary_) + ")");
  }
  kind_ = *kind;
  in_body_ = true;
  json_.clear();
  json_.reserve(std::min<std::size_t>(json_len_, kMaxReserve));
  binary_ = std::vector<std::uint8_t>();
  binary_.reserve(std::min<std::size_t>(binary_len_, kMaxReserve));
}

void FrameParser::finishFrame() {
  nlohmann::json meta = nlohmann::json::parse(json_, nullptr, /*allow_exceptions=*/false);
  if (meta.is_discarded() || !meta.is_object()) {
    fail(std::string("malformed ") + toString(kind_) + " frame: its JSON part is not a JSON object");
  }
  frames_.push_back(Frame{kind_, std::move(meta), std::move(binary_)});
  binary_ = std::vector<std::uint8_t>();
  json_.clear();
  json_.shrink_to_fit();
  in_body_ = false;
  prefix_have_ = 0;
}

void FrameParser::feed(const std::uint8_t* data, std::size_t size) {
  if (failed_) throw FrameError("the frame stream was already malformed");
  consumed_ += size;
  while (size > 0) {
    if (!in_body_) {
      std::size_t take = std::min(size, kPrefixSize - prefix_have_);
      std::memcpy(prefix_ + prefix_have_, data, take);
      prefix_have_ += take;
      data += take;
      size -= take;
      if (prefix_have_ < kPrefixSize) return;
      startFrame();
    }
    if (json_.size() < json_len_) {
      std::size_t take = std::min<std::size_t>(size, json_len_ - json_.size());
      json_.append(reinterpret_cast<const char*>(data), take);
      data += take;
      size -= take;
    }
    if (json_.size() == json_len_ && binary_.size() < binary_len_) {
      std::size_t take = std::min<std::size_t>(size, binary_len_ - binary_.size());
      binary_.insert(binary_.end(), data, data + take);
      data += take;
      size -= take;
    }
    if (json_.size() == json_len_ && binary_.size() == binary_len_) finishFrame();
  }
}

std::optional<Frame> FrameParser::next() {
  if (frames_.empty()) return std::nullopt;
  Frame frame = std::move(frames_.front());
  frames_.pop_front();
  return frame;
}

std::optional<int> Fragment::cell() const {
  auto it = meta.find("cell");
  if (it == meta.end() || it->is_null()) return std::nullopt;
  return it->get<int>();
}

namespace {

template <std::size_t N>
std::array<double, N> numbers(const nlohmann::json& meta, const char* key) {
  auto it = meta.find(key);
  if (it == meta.end() || !it->is_array() || it->size() != N) {
    throw StreamError(std::string("fragment metadata: ") + key + " is not " + std::to_string(N) +
                      " numbers");
  }
  std::array<double, N> out{};
  for (std::size_t i = 0; i < N; ++i) {
    if (!(*it)[i].is_number()) {
      throw StreamError(std::string("fragment metadata: ") + key + " is not numeric");
    }
    out[i] = (*it)[i].get<double>();
  }
  return out;
}

ConvexShape convexShape(const nlohmann::json& hull) {
  const auto& vertices = hull.at("vertices");
  const auto& triangles = hull.at("triangles");
  ConvexShape shape;
  for (const auto& v : vertices) {
    if (!v.is_array() || v.size() != 3) {
      throw StreamError("fragment metadata: a shape vertex is not 3 numbers");
    }
    shape.vertices.push_back({v[0].get<double>(), v[1].get<double>(), v[2].get<double>()});
  }
  for (const auto& t : triangles) {
    if (!t.is_array() || t.size() != 3) {
      throw StreamError("fragment metadata: a shape triangle is not 3 indices");
    }
    std::array<std::uint32_t, 3> tri{};
    for (std::size_t k = 0; k < 3; ++k) {
      auto i = t[k].get<std::int64_t>();
      if (i < 0 || static_cast<std::size_t>(i) >= shape.vertices.size()) {
        throw StreamError("fragment metadata: a shape triangle names a vertex it does not have");
      }
      tri[k] = static_cast<std::uint32_t>(i);
    }
    shape.triangles.push_back(tri);
  }
  return shape;
}

}  // namespace

double Fragment::mass() const {
  auto it = meta.find("mass");
  if (it == meta.end() || !it->is_number()) throw StreamError("fragment metadata: no mass");
  return it->get<double>();
}

std::array<double, 3> Fragment::centerOfMass() const {
  return numbers<3>(meta, "center_of_mass");
}
std::array<double, 3> Fragment::inertiaDiagonal() const {
  return numbers<3>(meta, "inertia_diagonal");
}
std::array<double, 4> Fragment::inertiaOrientation() const {
  return numbers<4>(meta, "inertia_orientation");
}
std::array<double, 3> Fragment::linearVelocity() const {
  return numbers<3>(meta, "linear_velocity");
}
std::array<double, 3> Fragment::angularVelocity() const {
  return numbers<3>(meta, "angular_velocity");
}

std::vector<ConvexShape> Fragment::shapes() const {
  std::vector<ConvexShape> out;
  auto it = meta.find("hulls");
  if (it == meta.end() || it->is_null()) return out;
  if (!it->is_array()) throw StreamError("fragment metadata: hulls is not a list");
  try {
    for (const auto& hull : *it) out.push_back(convexShape(hull));
  } catch (const nlohmann::json::exception& err) {
    throw StreamError(std::string("fragment metadata: malformed collision shape: ") + err.what());
  }
  return out;
}

std::optional<Fragment> StreamState::accept(Frame&& frame) {
  if (frame.kind == FrameKind::Head) {
    if (hasHeader()) throw StreamError("second HEAD frame in the stream");
    header_ = std::move(frame.meta);
    return std::nullopt;
  }
  if (!hasHeader()) {
    throw StreamError(std::string("stream starts with ") + toString(frame.kind) + ", not HEAD");
  }
  if (complete()) throw StreamError(std::string(toString(frame.kind)) + " frame after TAIL");
  switch (frame.kind) {
    case FrameKind::Frag:
      ++fragments_;
      return Fragment{std::move(frame.meta), std::move(frame.binary)};
    case FrameKind::Tail:
      trailer_ = std::move(frame.meta);
      return std::nullopt;
    case FrameKind::Fail:
    default: {
      std::string detail = "the fracture failed";
      auto it = frame.meta.find("detail");
      if (it != frame.meta.end() && it->is_string()) detail = it->get<std::string>();
      throw StreamError("fracture failed mid-stream: " + detail, std::move(frame.meta));
    }
  }
}

void StreamState::finish(const FrameParser& parser) const {
  if (parser.pending() > 0) {
    throw StreamError("the fragment stream ends inside a frame (" +
                      std::to_string(parser.pending()) + " bytes left)");
  }
  if (!complete()) throw StreamError("the fragment stream ended before its TAIL frame");
}

std::string StreamState::resultId() const {
  if (!header_.is_object()) return {};
  auto it = header_.find("result");
  return it != header_.end() && it->is_string() ? it->get<std::string>() : std::string();
}

}  // namespace cleave
