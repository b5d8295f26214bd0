// FractureStream: a fracture transfer driven by curl multi, one non-blocking poll() per tick.
#include <utility>

#include "client_impl.hpp"

namespace cleave {

struct FractureStream::Impl {
  detail::Request request;  // owns the body curl sends
  detail::HeaderList list;
  detail::StreamSink sink;
  CURLM* multi = nullptr;
  char errbuf[CURL_ERROR_SIZE] = {};
  bool finished = false;  // the transfer ended (successfully or not)
  bool ok = false;        // ... and the stream was complete
  std::exception_ptr error;

  Impl() = default;
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;

  ~Impl() { close(); }

  void close() noexcept {
    if (multi != nullptr) {
      if (sink.easy != nullptr) curl_multi_remove_handle(multi, sink.easy);
      curl_multi_cleanup(multi);
      multi = nullptr;
    }
    if (sink.easy != nullptr) {
      curl_easy_cleanup(sink.easy);
      sink.easy = nullptr;
    }
  }

  void start(const detail::Http& http) {
    sink.easy = curl_easy_init();
    multi = curl_multi_init();
    if (sink.easy == nullptr || multi == nullptr) throw TransportError("curl init failed");
    http.configure(sink.easy, request, list, errbuf);
    curl_easy_setopt(sink.easy, CURLOPT_WRITEFUNCTION, &detail::StreamSink::write);
    curl_easy_setopt(sink.easy, CURLOPT_WRITEDATA, &sink);
    curl_easy_setopt(sink.easy, CURLOPT_HEADERFUNCTION, &detail::HeaderSink::callback);
    curl_easy_setopt(sink.easy, CURLOPT_HEADERDATA, &sink.headers);
    if (curl_multi_add_handle(multi, sink.easy) != CURLM_OK) {
      throw TransportError("curl_multi_add_handle failed");
    }
    step();  // send the request now
  }

  // One non-blocking turn of the transfer.
  void step() {
    if (finished || multi == nullptr) return;
    int running = 0;
    CURLMcode mc = curl_multi_perform(multi, &running);
    if (mc != CURLM_OK) {
      finished = true;
      error = std::make_exception_ptr(
          TransportError(std::string("curl_multi_perform: ") + curl_multi_strerror(mc)));
      return;
    }
    int left = 0;
    while (CURLMsg* msg = curl_multi_info_read(multi, &left)) {
      if (msg->msg != CURLMSG_DONE) continue;
      finished = true;
      try {
        sink.finish(msg->data.result, errbuf);
        ok = true;
      } catch (...) {
        error = std::current_exception();
      }
      close();
      break;
    }
  }

  std::vector<Fragment> take() {
    std::vector<Fragment> out;
    out.reserve(sink.queue.size());
    while (!sink.queue.empty()) {
      out.push_back(std::move(sink.queue.front()));
      sink.queue.pop_front();
    }
    // Fragments completed before a failure are handed out first; then every call throws.
    if (out.empty() && error) std::rethrow_exception(error);
    return out;
  }
};

FractureStream::FractureStream(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
FractureStream::FractureStream(FractureStream&&) noexcept = default;
FractureStream& FractureStream::operator=(FractureStream&&) noexcept = default;
FractureStream::~FractureStream() = default;

std::vector<Fragment> FractureStream::poll() {
  impl_->step();
  return impl_->take();
}

std::vector<Fragment> FractureStream::wait(int timeout_ms) {
  if (!impl_->finished && impl_->multi != nullptr && impl_->sink.queue.empty()) {
    curl_multi_poll(impl_->multi, nullptr, 0, timeout_ms, nullptr);
  }
  return poll();
}

bool FractureStream::done() const noexcept {
  return impl_->finished && impl_->ok && impl_->sink.queue.empty();
}
bool FractureStream::finished() const noexcept {
  return impl_->finished && impl_->sink.queue.empty();
}
bool FractureStream::failed() const noexcept { return impl_->error != nullptr; }
bool FractureStream::hasHeader() const noexcept { return impl_->sink.state.hasHeader(); }
const json& FractureStream::header() const noexcept { return impl_->sink.state.header(); }
const json& FractureStream::trailer() const noexcept { return impl_->sink.state.trailer(); }
std::string FractureStream::resultId() const { return impl_->sink.state.resultId(); }
std::uint64_t FractureStream::bytesReceived() const noexcept {
  return impl_->sink.parser.consumed();
}
void FractureStream::cancel() noexcept {
  impl_->close();
  impl_->finished = true;
  impl_->sink.queue.clear();
}

FractureStream Client::openFracture(const std::string& mesh_id, const json& pattern,
                                   const Vec3& impact, const FractureOptions& options) {
  auto impl = std::make_unique<FractureStream::Impl>();
  impl->request = detail::fractureRequest("/v1/meshes/" + detail::escape(mesh_id) + "/fracture",
                                          pattern, impact, options);
  impl->start(impl_->http);
  return FractureStream(std::move(impl));
}

FractureStream Client::openFragmentFracture(const std::string& fragment_id, const json& pattern,
                                           const Vec3& impact, const FractureOptions& options) {
  auto impl = std::make_unique<FractureStream::Impl>();
  impl->request = detail::fractureRequest(
      "/v1/fragments/" + detail::escape(fragment_id) + "/fracture", pattern, impact, options);
  impl->start(impl_->http);
  return FractureStream(std::move(impl));
}

}  // namespace cleave
