// The `application/vnd.cleave.fragments` stream (service/cleave/api/frames.py):
// length-prefixed frames, each
//
//   offset  size  field
//   0       4     kind: ASCII "HEAD" | "FRAG" | "TAIL" | "FAIL"
//   4       4     J: length of the JSON part, unsigned 32-bit little-endian
//   8       4     B: length of the binary part, unsigned 32-bit little-endian
//   12      J     JSON part: one UTF-8 JSON object
//   12+J    B     binary part (FRAG: the fragment as GLB; otherwise empty)
//
// One HEAD first, a FRAG per fragment, then one TAIL (or a FAIL carrying a problem).
//
// FrameParser is a push parser: feed() whatever bytes arrived (any split, even one byte at
// a time), then take whole frames with next(). It never blocks and never does I/O; it
// keeps only the frame being received (not the whole body), so it fits in a game loop or
// any event loop. StreamState checks the frame order on top of it.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cleave/errors.hpp"

namespace cleave {

enum class FrameKind { Head, Frag, Tail, Fail };

/// "HEAD", "FRAG", "TAIL" or "FAIL".
const char* toString(FrameKind kind) noexcept;

/// One decoded frame.
struct Frame {
  FrameKind kind;
  nlohmann::json meta;           ///< the JSON part (an object)
  std::vector<std::uint8_t> binary;  ///< the binary part (a FRAG's GLB)
};

/// Incremental decoder of the frame stream.
///
///     cleave::FrameParser parser;
///     parser.feed(bytes, n);                 // whatever arrived
///     while (auto frame = parser.next()) { ... }
///
/// feed() throws FrameError on a malformed prefix (unknown kind, a length over the limits)
/// or a JSON part that is not a JSON object; after that the parser stays failed.
class FrameParser {
 public:
  static constexpr std::size_t kPrefixSize = 12;
  /// The service's own bound on a JSON part (64 MiB).
  static constexpr std::uint32_t kDefaultMaxJson = 64u * 1024u * 1024u;
  static constexpr std::uint32_t kDefaultMaxBinary = 1024u * 1024u * 1024u;

  explicit FrameParser(std::uint32_t max_json = kDefaultMaxJson,
                       std::uint32_t max_binary = kDefaultMaxBinary);

  /// Consume `size` bytes (copied; the caller's buffer may be reused at once).
  void feed(const std::uint8_t* data, std::size_t size);
  void feed(const char* data, std::size_t size) {
    feed(reinterpret_cast<const std::uint8_t*>(data), size);
  }

  /// The oldest complete frame not yet taken, if any.
  std::optional<Frame> next();

  /// Complete frames waiting for next().
  std::size_t ready() const noexcept { return frames_.size(); }
  /// Bytes received that do not yet form a whole frame (0 at a frame boundary).
  std::size_t pending() const noexcept;
  /// Every byte fed so far.
  std::uint64_t consumed() const noexcept { return consumed_; }
  /// feed() threw; the parser refuses more input.
  bool failed() const noexcept { return failed_; }

 private:
  void fail(const std::string& message);
  void startFrame();
  void finishFrame();

  std::uint32_t max_json_, max_binary_;
  std::uint8_t prefix_[kPrefixSize] = {};
  std::size_t prefix_have_ = 0;
  bool in_body_ = false;
  FrameKind kind_ = FrameKind::Head;
  std::uint32_t json_len_ = 0, binary_len_ = 0;
  std::string json_;
  std::vector<std::uint8_t> binary_;
  std::deque<Frame> frames_;
  std::uint64_t consumed_ = 0;
  bool failed_ = false;
};

/// One convex piece of a fragment's compound collision shape: vertices relative to the
/// centre of mass (mesh axes and units) and outward triangles (indices into `vertices`).
struct ConvexShape {
  std::vector<std::array<double, 3>> vertices;
  std::vector<std::array<std::uint32_t, 3>> triangles;
};

/// One fragment: its metadata (ID, cell, parent, volume, mass properties, hulls, bonds,
/// velocity) and its GLB bytes. The typed accessors below throw StreamError when the
/// metadata lacks the field or has it malformed.
struct Fragment {
  nlohmann::json meta;
  std::vector<std::uint8_t> glb;

  std::string id() const { return meta.at("id").get<std::string>(); }
  /// The pattern cell it came from; empty for a remainder piece.
  std::optional<int> cell() const;
  double volume() const { return meta.at("volume").get<double>(); }
  double mass() const;
  /// The centre of mass (mesh coordinates): the origin of the shapes and the GLB node.
  std::array<double, 3> centerOfMass() const;
  /// The principal moments of inertia (about the centre of mass).
  std::array<double, 3> inertiaDiagonal() const;
  /// The quaternion {x, y, z, w} rotating the principal axes into the mesh axes.
  std::array<double, 4> inertiaOrientation() const;
  std::array<double, 3> linearVelocity() const;
  /// Radians per second, mesh axes.
  std::array<double, 3> angularVelocity() const;
  /// The compound collision shape: any number of convex pieces (the metadata's `hulls`).
  std::vector<ConvexShape> shapes() const;
};

/// The order of a fracture stream: HEAD, FRAG*, then TAIL (FAIL throws StreamError).
class StreamState {
 public:
  /// Apply one frame; the fragment to hand out for a FRAG. Throws StreamError on a FAIL
  /// frame (carrying its problem) or a frame out of order.
  std::optional<Fragment> accept(Frame&& frame);
  /// The end of the body: throws StreamError unless TAIL was reached.
  void finish(const FrameParser& parser) const;

  bool hasHeader() const noexcept { return !header_.is_null(); }
  bool complete() const noexcept { return !trailer_.is_null(); }
  /// The HEAD frame (schema, version, mesh, pattern, result IDs, cells); null before.
  const nlohmann::json& header() const noexcept { return header_; }
  /// The TAIL frame (status, fragments, timings); null until reached.
  const nlohmann::json& trailer() const noexcept { return trailer_; }
  /// The stored result's ID (HEAD's `result`), empty before HEAD.
  std::string resultId() const;
  std::size_t fragments() const noexcept { return fragments_; }

 private:
  nlohmann::json header_;
  nlohmann::json trailer_;
  std::size_t fragments_ = 0;
};

}  // namespace cleave
