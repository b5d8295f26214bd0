// Internal: libcurl plumbing shared by the client and the fracture streams.
#pragma once

#include <curl/curl.h>

#include <cstddef>
#include <deque>
#include <exception>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "cleave/client.hpp"

namespace cleave::detail {

struct Request {
  std::string method = "GET";
  std::string path;  ///< already escaped, starting with '/'
  std::vector<std::pair<std::string, std::string>> query;
  std::string body;
  std::string content_type;
  std::string accept = "application/json";
  bool send_key = true;
};

struct Response {
  long status = 0;
  std::map<std::string, std::string> headers;  ///< names in lower case
  std::string body;
};

/// Collects response headers (the last response's, after any 1xx).
struct HeaderSink {
  std::map<std::string, std::string> headers;
  static std::size_t callback(char* data, std::size_t size, std::size_t count, void* self);
};

/// Curl headers list, freed on destruction.
struct HeaderList {
  curl_slist* list = nullptr;
  HeaderList() = default;
  HeaderList(const HeaderList&) = delete;
  HeaderList& operator=(const HeaderList&) = delete;
  ~HeaderList() { curl_slist_free_all(list); }
  void add(const std::string& line);
};

/// The receiving end of a fracture response: frames are parsed inside the curl write
/// callback; each fragment goes to the callback (blocking fracture) or a queue (poll()).
/// An error response's body is kept instead, for its problem details.
struct StreamSink {
  CURL* easy = nullptr;
  FrameParser parser;
  StreamState state;
  FragmentCallback callback;
  std::deque<Fragment> queue;
  HeaderSink headers;
  long status = 0;
  std::string error_body;
  std::exception_ptr failure;

  static std::size_t write(char* data, std::size_t size, std::size_t count, void* self);
  /// After the transfer: throw what went wrong (ApiError, StreamError, TransportError).
  void finish(CURLcode code, const char* errbuf);
};

class Http {
 public:
  Http(std::string base_url, std::string api_key, ClientOptions options);
  ~Http();
  Http(const Http&) = delete;
  Http& operator=(const Http&) = delete;

  const std::string& baseUrl() const noexcept { return base_url_; }
  const std::string& apiKey() const noexcept { return api_key_; }

  /// A whole request on the client's own handle (kept-alive connection).
  Response send(const Request& request);
  /// The client's own handle (kept-alive connection), reset and configured for `request`;
  /// the caller sets the write and header callbacks and runs curl_easy_perform.
  CURL* prepare(const Request& request, HeaderList& list);
  /// Configure `easy` for `request` (body pointer must outlive the transfer).
  void configure(CURL* easy, const Request& request, HeaderList& list, char* errbuf) const;
  /// The error text of the client's handle's last transfer.
  const char* errbuf() const noexcept { return errbuf_; }

  std::string url(const Request& request) const;

 private:
  CURL* handle();

  std::string base_url_, api_key_;
  ClientOptions options_;
  CURL* easy_ = nullptr;
  char errbuf_[CURL_ERROR_SIZE] = {};
};

/// `segment` percent-encoded for a URL path.
std::string escape(const std::string& segment);
/// The ApiError of an error response.
ApiError problemOf(long status, const std::string& body,
                   const std::map<std::string, std::string>& headers);
/// Throw the response's problem unless it succeeded.
void check(const Response& response);
/// Init libcurl once per process.
void globalInit();

}  // namespace cleave::detail
