#include "cleave/client.hpp"

#include <chrono>
#include <fstream>
#include <iterator>
#include <thread>

#include "client_impl.hpp"

namespace cleave {

using detail::escape;
using detail::Request;
using detail::Response;

namespace {

json jsonArray(const Vec3& v) { return json::array({v[0], v[1], v[2]}); }

json asObject(const Response& response) {
  detail::check(response);
  json data = json::parse(response.body, nullptr, false);
  if (data.is_discarded() || !data.is_object()) {
    throw Error("expected a JSON object in the response (status " +
                std::to_string(response.status) + ")");
  }
  return data;
}

Bytes asBytes(const Response& response) {
  detail::check(response);
  return Bytes(response.body.begin(), response.body.end());
}

Request get(std::string path, std::string accept = "application/json") {
  Request r;
  r.path = std::move(path);
  r.accept = std::move(accept);
  return r;
}

Request postJson(std::string path, const json& body) {
  Request r;
  r.method = "POST";
  r.path = std::move(path);
  r.body = body.dump();
  r.content_type = "application/json";
  return r;
}

std::string extension(const std::string& name) {
  auto slash = name.find_last_of('/');
  auto dot = name.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return {};
  std::string ext = name.substr(dot + 1);
  for (auto& ch : ext) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return ext;
}

std::string meshMedia(const std::string& filename, const std::string& format) {
  std::string key = !format.empty() ? format : extension(filename);
  if (key == "obj") return "model/obj";
  if (key == "stl") return "model/stl";
  if (key == "ply") return "model/ply";
  if (key == "glb") return "model/gltf-binary";
  if (key == "gltf") return "model/gltf+json";
  return "application/octet-stream";
}

json fractureBody(const json& pattern, const Vec3& impact, const FractureOptions& o) {
  json body = {{"pattern", pattern}, {"impact", jsonArray(impact)}, {"seed", o.seed}};
  if (o.direction) body["direction"] = jsonArray(*o.direction);
  if (o.radius) body["radius"] = *o.radius;
  if (o.scale) body["scale"] = *o.scale;
  if (o.options.is_object() && !o.options.empty()) body["options"] = o.options;
  return body;
}

Request uploadRequest(std::string blob, const std::string& filename, const UploadOptions& o) {
  Request r;
  r.method = "POST";
  r.path = "/v1/meshes";
  r.body = std::move(blob);
  r.content_type = meshMedia(filename, o.format);
  if (!o.name.empty()) r.query.emplace_back("name", o.name);
  if (!o.format.empty()) r.query.emplace_back("format", o.format);
  if (o.max_hull_vertices) r.query.emplace_back("max_hull_vertices", std::to_string(*o.max_hull_vertices));
  return r;
}

std::string readText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error("cannot read " + path);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

}  // namespace

Request detail::fractureRequest(std::string path, const json& pattern, const Vec3& impact,
                                const FractureOptions& options) {
  Request r = postJson(std::move(path), fractureBody(pattern, impact, options));
  r.accept = kFramesMedia;
  return r;
}

Bytes readFile(const std::string& path) {
  std::string text = readText(path);
  return Bytes(text.begin(), text.end());
}

Client::Client(std::string base_url, std::string api_key, ClientOptions options)
    : impl_(std::make_unique<Impl>(std::move(base_url), std::move(api_key), options)) {}
Client::Client(Client&&) noexcept = default;
Client& Client::operator=(Client&&) noexcept = default;
Client::~Client() = default;

const std::string& Client::baseUrl() const noexcept { return impl_->http.baseUrl(); }

// -- service ------------------------------------------------------------------------------

json Client::health() { return asObject(impl_->http.send(get("/healthz"))); }
json Client::ready() { return asObject(impl_->http.send(get("/readyz"))); }

// -- patterns -----------------------------------------------------------------------------

json Client::createPattern(const std::string& kind, std::optional<int> cells, int seed,
                           const std::string& region, const json& params) {
  json body = {{"kind", kind}, {"seed", seed}, {"region", region}};
  if (params.is_object()) {
    for (auto it = params.begin(); it != params.end(); ++it) body[it.key()] = it.value();
  }
  if (cells) body["cells"] = *cells;
  return asObject(impl_->http.send(postJson("/v1/patterns", body)));
}

json Client::uploadPattern(const Bytes& data) {
  Request r;
  r.method = "POST";
  r.path = "/v1/patterns";
  r.body.assign(data.begin(), data.end());
  r.content_type = kPatternMedia;
  return asObject(impl_->http.send(r));
}

json Client::listPatterns() {
  return asObject(impl_->http.send(get("/v1/patterns"))).at("patterns");
}

json Client::getPattern(const std::string& id) {
  return asObject(impl_->http.send(get("/v1/patterns/" + escape(id))));
}

Bytes Client::downloadPattern(const std::string& id) {
  return asBytes(impl_->http.send(get("/v1/patterns/" + escape(id) + "/file", "*/*")));
}

json Client::patternCells(const std::string& id) {
  return asObject(impl_->http.send(get("/v1/patterns/" + escape(id) + "/cells")));
}

// -- meshes -------------------------------------------------------------------------------

json Client::startMeshUpload(const std::string& path, const UploadOptions& options) {
  return asObject(impl_->http.send(uploadRequest(readText(path), path, options)));
}

json Client::startMeshUpload(const Bytes& data, const UploadOptions& options) {
  return asObject(
      impl_->http.send(uploadRequest(std::string(data.begin(), data.end()), "", options)));
}

json Client::waitJob(const std::string& job_id, const Progress& progress, double timeout,
                     double poll_interval) {
  using clock = std::chrono::steady_clock;
  auto deadline = clock::now() + std::chrono::duration<double>(timeout);
  double last = -1.0;
  while (true) {
    json job = asObject(impl_->http.send(get("/v1/jobs/" + escape(job_id))));
    double fraction = job.value("progress", 0.0);
    if (progress && fraction != last) {
      last = fraction;
      progress(fraction);
    }
    std::string status = job.value("status", "");
    if (status == "succeeded") return job;
    if (status == "failed") throw JobFailedError(job);
    if (clock::now() > deadline) {
      throw JobTimeoutError("job " + job_id + " still " + status + " after " +
                            std::to_string(timeout) + " s");
    }
    std::this_thread::sleep_for(std::chrono::duration<double>(poll_interval));
  }
}

json Client::uploadMesh(const std::string& path, const UploadOptions& options) {
  json job = startMeshUpload(path, options);
  json done = waitJob(job.at("id").get<std::string>(), options.progress, options.timeout);
  return getMesh(done.at("result").at("mesh_id").get<std::string>());
}

json Client::uploadMesh(const Bytes& data, const UploadOptions& options) {
  json job = startMeshUpload(data, options);
  json done = waitJob(job.at("id").get<std::string>(), options.progress, options.timeout);
  return getMesh(done.at("result").at("mesh_id").get<std::string>());
}

json Client::getMesh(const std::string& id) {
  return asObject(impl_->http.send(get("/v1/meshes/" + escape(id))));
}

json Client::listMeshes() { return asObject(impl_->http.send(get("/v1/meshes"))).at("meshes"); }

Bytes Client::downloadMesh(const std::string& id) {
  return asBytes(impl_->http.send(get("/v1/meshes/" + escape(id) + "/file", "*/*")));
}

void Client::deleteMesh(const std::string& id) {
  Request r = get("/v1/meshes/" + escape(id));
  r.method = "DELETE";
  detail::check(impl_->http.send(r));
}

// -- fracture -----------------------------------------------------------------------------

namespace {

FractureSummary runStream(detail::Http& http, const Request& request,
                          const FragmentCallback& on_fragment) {
  detail::StreamSink sink;
  sink.callback = on_fragment ? on_fragment : [](Fragment&&) {};
  detail::HeaderList list;
  sink.easy = http.prepare(request, list);
  curl_easy_setopt(sink.easy, CURLOPT_WRITEFUNCTION, &detail::StreamSink::write);
  curl_easy_setopt(sink.easy, CURLOPT_WRITEDATA, &sink);
  curl_easy_setopt(sink.easy, CURLOPT_HEADERFUNCTION, &detail::HeaderSink::callback);
  curl_easy_setopt(sink.easy, CURLOPT_HEADERDATA, &sink.headers);
  CURLcode code = curl_easy_perform(sink.easy);
  sink.finish(code, http.errbuf());
  return FractureSummary{sink.state.header(), sink.state.trailer(), sink.state.resultId(),
                         sink.state.fragments()};
}

}  // namespace

FractureSummary Client::fracture(const std::string& mesh_id, const json& pattern,
                                 const Vec3& impact, const FractureOptions& options,
                                 const FragmentCallback& on_fragment) {
  return runStream(impl_->http,
                   detail::fractureRequest("/v1/meshes/" + escape(mesh_id) + "/fracture", pattern, impact,
                                   options),
                   on_fragment);
}

FractureSummary Client::fractureFragment(const std::string& fragment_id, const json& pattern,
                                         const Vec3& impact, const FractureOptions& options,
                                         const FragmentCallback& on_fragment) {
  return runStream(impl_->http,
                   detail::fractureRequest("/v1/fragments/" + escape(fragment_id) + "/fracture", pattern,
                                   impact, options),
                   on_fragment);
}

Bytes Client::fractureGlb(const std::string& mesh_id, const json& pattern, const Vec3& impact,
                          const FractureOptions& options) {
  Request r = postJson("/v1/meshes/" + escape(mesh_id) + "/fracture",
                       fractureBody(pattern, impact, options));
  r.accept = kGlbMedia;
  return asBytes(impl_->http.send(r));
}

json Client::getResult(const std::string& id) {
  return asObject(impl_->http.send(get("/v1/results/" + escape(id))));
}

Bytes Client::downloadResult(const std::string& id) {
  return asBytes(impl_->http.send(get("/v1/results/" + escape(id) + "/glb", kGlbMedia)));
}

json Client::getFragment(const std::string& id) {
  return asObject(impl_->http.send(get("/v1/fragments/" + escape(id))));
}

Bytes Client::downloadFragment(const std::string& id) {
  return asBytes(impl_->http.send(get("/v1/fragments/" + escape(id) + "/glb", kGlbMedia)));
}

// -- swap variants ------------------------------------------------------------------------

json Client::startVariants(const std::string& mesh_id, const json& pattern, int count,
                           const VariantOptions& o) {
  json body = {{"pattern", pattern}, {"count", count}, {"seed", o.seed}};
  if (o.radius) body["radius"] = *o.radius;
  if (o.scale) body["scale"] = *o.scale;
  if (o.options.is_object() && !o.options.empty()) body["options"] = o.options;
  return asObject(impl_->http.send(postJson("/v1/meshes/" + escape(mesh_id) + "/variants", body)));
}

json Client::buildVariants(const std::string& mesh_id, const json& pattern, int count,
                           const VariantOptions& options) {
  json job = startVariants(mesh_id, pattern, count, options);
  json done = waitJob(job.at("id").get<std::string>(), options.progress, options.timeout);
  std::string set_id = done.at("result").at("set_id").get<std::string>();
  json listing = listVariants(mesh_id);
  for (const auto& set : listing.at("sets")) {
    if (set.value("id", "") == set_id) return set;
  }
  throw Error("variant set " + set_id + " is not listed for mesh " + mesh_id);
}

json Client::listVariants(const std::string& mesh_id) {
  return asObject(impl_->http.send(get("/v1/meshes/" + escape(mesh_id) + "/variants")));
}

json Client::swap(const std::string& mesh_id, const Vec3& impact, const SwapOptions& o) {
  json body = {{"impact", jsonArray(impact)}};
  if (o.direction) body["direction"] = jsonArray(*o.direction);
  if (!o.set_id.empty()) body["set"] = o.set_id;
  return asObject(impl_->http.send(postJson("/v1/meshes/" + escape(mesh_id) + "/swap", body)));
}

Bytes Client::downloadVariant(const std::string& id) {
  return asBytes(impl_->http.send(get("/v1/variants/" + escape(id), kGlbMedia)));
}

}  // namespace cleave
