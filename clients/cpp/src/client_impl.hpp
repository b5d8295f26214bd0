// Internal: the client's state, shared by client.cpp and stream.cpp.
#pragma once

#include "http.hpp"

namespace cleave {

struct Client::Impl {
  detail::Http http;
  Impl(std::string base_url, std::string api_key, ClientOptions options)
      : http(std::move(base_url), std::move(api_key), options) {}
};

namespace detail {
/// POST `path` with a fracture body, asking for the frame stream.
Request fractureRequest(std::string path, const json& pattern, const Vec3& impact,
                        const FractureOptions& options);
}  // namespace detail

}  // namespace cleave
