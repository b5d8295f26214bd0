#include "http.hpp"

#include <algorithm>
#include <cctype>
#include <mutex>
#include <stdexcept>

namespace cleave::detail {
namespace {

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

std::string trim(const std::string& s) {
  auto begin = s.find_first_not_of(" \t\r\n");
  if (begin == std::string::npos) return {};
  auto end = s.find_last_not_of(" \t\r\n");
  return s.substr(begin, end - begin + 1);
}

std::size_t collect(char* data, std::size_t size, std::size_t count, void* self) {
  static_cast<std::string*>(self)->append(data, size * count);
  return size * count;
}

std::string reason(long status) {
  switch (status) {
    case 400: return "Bad Request";
    case 401: return "Unauthorized";
    case 403: return "Forbidden";
    case 404: return "Not Found";
    case 409: return "Conflict";
    case 413: return "Content Too Large";
    case 415: return "Unsupported Media Type";
    case 422: return "Unprocessable Content";
    case 500: return "Internal Server Error";
    case 503: return "Service Unavailable";
    default: return "HTTP " + std::to_string(status);
  }
}

// Curl's error text for a failed transfer.
std::string curlError(CURLcode code, const char* errbuf) {
  std::string text = curl_easy_strerror(code);
  if (errbuf != nullptr && errbuf[0] != '\0') text += std::string(": ") + errbuf;
  return text;
}

}  // namespace

void globalInit() {
  static std::once_flag once;
  std::call_once(once, [] {
    if (curl_global_init(CURL_GLOBAL_DEFAULT) != CURLE_OK) {
      throw TransportError("curl_global_init failed");
    }
  });
}

std::size_t HeaderSink::callback(char* data, std::size_t size, std::size_t count, void* self) {
  auto* sink = static_cast<HeaderSink*>(self);
  std::string line(data, size * count);
  if (line.rfind("HTTP/", 0) == 0) {
    sink->headers.clear();  // a new response (after 100 Continue, a redirect...)
  } else {
    auto colon = line.find(':');
    if (colon != std::string::npos) {
      sink->headers[lower(trim(line.substr(0, colon)))] = trim(line.substr(colon + 1));
    }
  }
  return size * count;
}

void HeaderList::add(const std::string& line) {
  curl_slist* next = curl_slist_append(list, line.c_str());
  if (next == nullptr) throw std::bad_alloc();
  list = next;
}

std::string escape(const std::string& segment) {
  std::string out;
  static const char* hex = "0123456789ABCDEF";
  for (unsigned char c : segment) {
    if (std::isalnum(c) || c == '-' || c == '_' || c == '.' || c == '~') {
      out += static_cast<char>(c);
    } else {
      out += '%';
      out += hex[c >> 4];
      out += hex[c & 15];
    }
  }
  return out;
}

ApiError problemOf(long status, const std::string& body,
                   const std::map<std::string, std::string>& headers) {
  nlohmann::json problem = nlohmann::json::parse(body, nullptr, false);
  if (problem.is_discarded() || !problem.is_object()) {
    problem = {{"type", "about:blank"},
               {"title", reason(status)},
               {"status", status},
               {"detail", body.substr(0, 500)}};
  }
  return ApiError(static_cast<int>(status), std::move(problem), headers);
}

void check(const Response& response) {
  if (response.status >= 400) throw problemOf(response.status, response.body, response.headers);
}

Http::Http(std::string base_url, std::string api_key, ClientOptions options)
    : base_url_(std::move(base_url)), api_key_(std::move(api_key)), options_(options) {
  while (!base_url_.empty() && base_url_.back() == '/') base_url_.pop_back();
  globalInit();
}

Http::~Http() {
  if (easy_ != nullptr) curl_easy_cleanup(easy_);
}

CURL* Http::handle() {
  if (easy_ == nullptr) {
    easy_ = curl_easy_init();
    if (easy_ == nullptr) throw TransportError("curl_easy_init failed");
  } else {
    curl_easy_reset(easy_);  // keeps the live connection
  }
  return easy_;
}

std::string Http::url(const Request& request) const {
  std::string out = base_url_ + request.path;
  char sep = '?';
  for (const auto& [key, value] : request.query) {
    out += sep;
    out += escape(key) + "=" + escape(value);
    sep = '&';
  }
  return out;
}

void Http::configure(CURL* easy, const Request& request, HeaderList& list, char* errbuf) const {
  std::string target = url(request);
  curl_easy_setopt(easy, CURLOPT_URL, target.c_str());  // curl copies strings
  curl_easy_setopt(easy, CURLOPT_NOSIGNAL, 1L);
  curl_easy_setopt(easy, CURLOPT_TCP_NODELAY, 1L);
  curl_easy_setopt(easy, CURLOPT_ERRORBUFFER, errbuf);
  errbuf[0] = '\0';
  curl_easy_setopt(easy, CURLOPT_CONNECTTIMEOUT_MS,
                   static_cast<long>(options_.connect_timeout * 1000.0));
  // A read timeout rather than a total one: abandon a transfer idle for `timeout` seconds.
  curl_easy_setopt(easy, CURLOPT_LOW_SPEED_LIMIT, 1L);
  curl_easy_setopt(easy, CURLOPT_LOW_SPEED_TIME, std::max(1L, static_cast<long>(options_.timeout)));
  curl_easy_setopt(easy, CURLOPT_USERAGENT, "cleave-cpp/0.1");
  list.add("Accept: " + request.accept);
  list.add("Expect:");  // no 100-continue round trip on uploads
  if (request.send_key && !api_key_.empty()) list.add("X-API-Key: " + api_key_);
  if (!request.content_type.empty()) list.add("Content-Type: " + request.content_type);
  if (request.method == "POST") {
    curl_easy_setopt(easy, CURLOPT_POST, 1L);
    curl_easy_setopt(easy, CURLOPT_POSTFIELDS, request.body.data());
    curl_easy_setopt(easy, CURLOPT_POSTFIELDSIZE_LARGE,
                     static_cast<curl_off_t>(request.body.size()));
  } else if (request.method != "GET") {
    curl_easy_setopt(easy, CURLOPT_CUSTOMREQUEST, request.method.c_str());
  }
  curl_easy_setopt(easy, CURLOPT_HTTPHEADER, list.list);
}

CURL* Http::prepare(const Request& request, HeaderList& list) {
  CURL* easy = handle();
  configure(easy, request, list, errbuf_);
  return easy;
}

Response Http::send(const Request& request) {
  Response response;
  HeaderSink headers;
  HeaderList list;
  CURL* easy = prepare(request, list);
  curl_easy_setopt(easy, CURLOPT_WRITEFUNCTION, &collect);
  curl_easy_setopt(easy, CURLOPT_WRITEDATA, &response.body);
  curl_easy_setopt(easy, CURLOPT_HEADERFUNCTION, &HeaderSink::callback);
  curl_easy_setopt(easy, CURLOPT_HEADERDATA, &headers);
  CURLcode code = curl_easy_perform(easy);
  curl_easy_getinfo(easy, CURLINFO_RESPONSE_CODE, &response.status);
  if (code != CURLE_OK) {
    throw TransportError(request.method + " " + url(request) + ": " + curlError(code, errbuf_));
  }
  response.headers = std::move(headers.headers);
  return response;
}

std::size_t StreamSink::write(char* data, std::size_t size, std::size_t count, void* self) {
  auto* sink = static_cast<StreamSink*>(self);
  std::size_t n = size * count;
  try {
    if (sink->status == 0) curl_easy_getinfo(sink->easy, CURLINFO_RESPONSE_CODE, &sink->status);
    if (sink->status >= 400) {
      if (sink->error_body.size() < (1u << 20)) sink->error_body.append(data, n);
      return n;
    }
    sink->parser.feed(data, n);
    while (auto frame = sink->parser.next()) {
      auto fragment = sink->state.accept(std::move(*frame));
      if (!fragment) continue;
      if (sink->callback) {
        sink->callback(std::move(*fragment));
      } else {
        sink->queue.push_back(std::move(*fragment));
      }
    }
    return n;
  } catch (...) {
    sink->failure = std::current_exception();
    return n == 0 ? 1 : 0;  // any other count aborts the transfer
  }
}

void StreamSink::finish(CURLcode code, const char* errbuf) {
  if (failure) std::rethrow_exception(failure);
  if (status == 0) curl_easy_getinfo(easy, CURLINFO_RESPONSE_CODE, &status);
  if (code != CURLE_OK) {
    if (status >= 200 && status < 300 && parser.consumed() > 0) {
      throw StreamError("the fragment stream broke: " + curlError(code, errbuf));
    }
    throw TransportError("fracture request failed: " + curlError(code, errbuf));
  }
  if (status >= 400) throw problemOf(status, error_body, headers.headers);
  state.finish(parser);
}

}  // namespace cleave::detail
