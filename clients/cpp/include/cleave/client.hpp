// The Cleave C++ client: every operation of the HTTP API (see openapi/openapi.json),
// mirroring the Python client (clients/python/cleave_client).
//
//     cleave::Client cleave("http://127.0.0.1:8000", "my-key");
//     auto mesh = cleave.uploadMesh("spot.obj");
//     auto pattern = cleave.createPattern("uniform", 24, 7);
//     cleave.fracture(mesh["id"], pattern["id"], {0.1, 0.2, 0.3}, {},
//                     [](cleave::Fragment&& f) { /* spawn it */ });
//
// Errors are exceptions derived from cleave::Error (std::runtime_error): ApiError for a
// problem response (status, type, title, detail, the problem JSON), StreamError for a
// fracture that failed mid-stream, TransportError when the request could not be made.
// A Client is not thread-safe: use one per thread (each keeps its own connection).
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cleave/errors.hpp"
#include "cleave/frames.hpp"

namespace cleave {

using json = nlohmann::json;
using Bytes = std::vector<std::uint8_t>;
using Vec3 = std::array<double, 3>;
/// Job progress, a fraction in [0, 1], reported on every change.
using Progress = std::function<void(double)>;
/// Called once per fragment, in stream order, as soon as its frame is complete.
using FragmentCallback = std::function<void(Fragment&&)>;

inline constexpr const char* kFramesMedia = "application/vnd.cleave.fragments";
inline constexpr const char* kGlbMedia = "model/gltf-binary";
inline constexpr const char* kPatternMedia = "application/vnd.cleave.pattern";

struct ClientOptions {
  /// Seconds without any progress on a transfer before it is abandoned (like a read
  /// timeout: a long fracture stream that keeps sending is never cut).
  double timeout = 60.0;
  double connect_timeout = 10.0;
};

struct UploadOptions {
  std::string name;    ///< the mesh's name (default: the server's)
  std::string format;  ///< obj, stl, ply, glb, gltf (default: from the file name)
  std::optional<int> max_hull_vertices;
  Progress progress;      ///< preparation progress while waiting
  double timeout = 600.0;  ///< seconds to wait for the preparation job
};

struct FractureOptions {
  std::optional<Vec3> direction;  ///< impact direction (default: the server's)
  std::optional<double> radius;
  std::optional<double> scale;
  int seed = 0;
  json options = json::object();  ///< engine options, sent when not empty
};

struct VariantOptions {
  int seed = 0;
  std::optional<double> radius;
  std::optional<double> scale;
  json options = json::object();
  Progress progress;
  double timeout = 1800.0;
};

struct SwapOptions {
  std::optional<Vec3> direction;
  std::string set_id;  ///< a named variant set (default: the mesh's current set)
};

/// What a blocking fracture() returns once the stream ended with TAIL.
struct FractureSummary {
  json header;   ///< the HEAD frame
  json trailer;  ///< the TAIL frame (status, fragments, timings)
  std::string result_id;
  std::size_t fragments = 0;
};

/// A fracture in flight, driven without blocking (curl multi): call poll() once per tick
/// of your loop; it reads whatever bytes arrived and returns the fragments completed.
///
///     auto stream = cleave.openFracture(mesh_id, "uniform-200", impact);
///     while (!stream.done()) {              // in the game loop, once per tick
///       for (auto& fragment : stream.poll()) spawn(std::move(fragment));
///       ...
///     }
///
/// poll() throws ApiError (the request was refused), StreamError (FAIL frame, cut off or
/// malformed) or TransportError; a failed stream keeps throwing that error (failed() is
/// true, done() stays false). Destroying the stream cancels the transfer.
class FractureStream {
 public:
  FractureStream(FractureStream&&) noexcept;
  FractureStream& operator=(FractureStream&&) noexcept;
  FractureStream(const FractureStream&) = delete;
  FractureStream& operator=(const FractureStream&) = delete;
  ~FractureStream();

  /// Never blocks: transfer what the socket has, return the fragments now complete.
  std::vector<Fragment> poll();
  /// Block up to `timeout_ms` for network activity (for loops that may sleep), then poll().
  std::vector<Fragment> wait(int timeout_ms);
  /// TAIL was reached, the transfer finished and every fragment was taken.
  bool done() const noexcept;
  /// Nothing more will come: done, failed or cancelled (every fragment taken).
  bool finished() const noexcept;
  /// The stream failed: poll() throws its error (every time, once the fragments completed
  /// before the failure were taken).
  bool failed() const noexcept;
  /// HEAD arrived (header(), resultId() are known).
  bool hasHeader() const noexcept;
  const json& header() const noexcept;
  /// The TAIL frame, null until done.
  const json& trailer() const noexcept;
  std::string resultId() const;
  /// Bytes of the body received so far.
  std::uint64_t bytesReceived() const noexcept;
  /// Abort the transfer (done() stays false).
  void cancel() noexcept;

  struct Impl;

 private:
  friend class Client;
  explicit FractureStream(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

class Client {
 public:
  /// `api_key` is sent as X-API-Key (needed for writes when the server has one); empty:
  /// no key.
  explicit Client(std::string base_url = "http://127.0.0.1:8000", std::string api_key = "",
                  ClientOptions options = {});
  Client(Client&&) noexcept;
  Client& operator=(Client&&) noexcept;
  Client(const Client&) = delete;
  Client& operator=(const Client&) = delete;
  ~Client();

  const std::string& baseUrl() const noexcept;

  // -- service ------------------------------------------------------------------------
  json health();  ///< GET /healthz
  json ready();   ///< GET /readyz (ApiError 503 while warming up)

  // -- patterns -----------------------------------------------------------------------
  /// Generate a pattern on the service (same parameters, same ID); its metadata.
  /// `params`: kind options (bias, sectors, ...), merged into the body.
  json createPattern(const std::string& kind, std::optional<int> cells = std::nullopt,
                     int seed = 0, const std::string& region = "cube",
                     const json& params = json::object());
  /// Upload a `.cpat` pattern file; its metadata.
  json uploadPattern(const Bytes& data);
  json listPatterns();  ///< every stored pattern's metadata (an array)
  json getPattern(const std::string& pattern_id);
  Bytes downloadPattern(const std::string& pattern_id);
  json patternCells(const std::string& pattern_id);

  // -- meshes -------------------------------------------------------------------------
  /// Upload a mesh file; the preparation job (202) without waiting.
  json startMeshUpload(const std::string& path, const UploadOptions& options = {});
  json startMeshUpload(const Bytes& data, const UploadOptions& options);
  /// Poll a job until it succeeds (JobFailedError, JobTimeoutError otherwise).
  json waitJob(const std::string& job_id, const Progress& progress = {}, double timeout = 600.0,
               double poll_interval = 0.1);
  /// Upload a mesh, wait for its preparation; the prepared mesh's metadata.
  json uploadMesh(const std::string& path, const UploadOptions& options = {});
  json uploadMesh(const Bytes& data, const UploadOptions& options);
  json getMesh(const std::string& mesh_id);
  json listMeshes();  ///< an array
  Bytes downloadMesh(const std::string& mesh_id);
  void deleteMesh(const std::string& mesh_id);

  // -- fracture -----------------------------------------------------------------------
  /// Fracture a mesh, blocking until the stream ends; `on_fragment` is called from inside
  /// the transfer as each FRAG frame completes. `pattern`: an ID or an inline pattern
  /// object.
  FractureSummary fracture(const std::string& mesh_id, const json& pattern, const Vec3& impact,
                           const FractureOptions& options, const FragmentCallback& on_fragment);
  /// fracture() with the default options (seed 0).
  FractureSummary fracture(const std::string& mesh_id, const json& pattern, const Vec3& impact,
                           const FragmentCallback& on_fragment) {
    return fracture(mesh_id, pattern, impact, FractureOptions{}, on_fragment);
  }
  /// Fracture a fragment of an earlier result again (blocking, like fracture()).
  FractureSummary fractureFragment(const std::string& fragment_id, const json& pattern,
                                   const Vec3& impact, const FractureOptions& options,
                                   const FragmentCallback& on_fragment);
  /// Start a fracture and return at once; drive it with FractureStream::poll().
  FractureStream openFracture(const std::string& mesh_id, const json& pattern,
                              const Vec3& impact, const FractureOptions& options = {});
  FractureStream openFragmentFracture(const std::string& fragment_id, const json& pattern,
                                      const Vec3& impact, const FractureOptions& options = {});
  /// Fracture a mesh and get one GLB (a node per fragment, physics in extras).
  Bytes fractureGlb(const std::string& mesh_id, const json& pattern, const Vec3& impact,
                    const FractureOptions& options = {});
  json getResult(const std::string& result_id);
  Bytes downloadResult(const std::string& result_id);  ///< the result as one GLB
  json getFragment(const std::string& fragment_id);
  Bytes downloadFragment(const std::string& fragment_id);  ///< one fragment's GLB

  // -- swap variants ------------------------------------------------------------------
  /// Start building a variant set; the job (202) without waiting.
  json startVariants(const std::string& mesh_id, const json& pattern, int count,
                     const VariantOptions& options = {});
  /// Build a variant set and wait for it; its manifest (sites, normals, IDs).
  json buildVariants(const std::string& mesh_id, const json& pattern, int count,
                     const VariantOptions& options = {});
  json listVariants(const std::string& mesh_id);  ///< `sets` and the `current` one
  /// The best variant for an impact: variant_id, distance, transform...
  json swap(const std::string& mesh_id, const Vec3& impact, const SwapOptions& options = {});
  Bytes downloadVariant(const std::string& variant_id);  ///< a variant's GLB

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

/// The bytes of a file (cleave::Error if it cannot be read).
Bytes readFile(const std::string& path);

}  // namespace cleave
