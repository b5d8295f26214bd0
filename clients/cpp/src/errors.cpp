#include "cleave/errors.hpp"

#include <cstdlib>
#include <utility>

namespace cleave {
namespace {

std::string field(const nlohmann::json& problem, const char* key, const char* fallback) {
  if (problem.is_object()) {
    auto it = problem.find(key);
    if (it != problem.end()) return it->is_string() ? it->get<std::string>() : it->dump();
  }
  return fallback;
}

std::string message(int status, const nlohmann::json& problem) {
  return std::to_string(status) + " " + field(problem, "title", "") + ": " +
         field(problem, "detail", "");
}

}  // namespace

ApiError::ApiError(int status, nlohmann::json problem, std::map<std::string, std::string> headers)
    : Error(message(status, problem)),
      status_(status),
      problem_(std::move(problem)),
      headers_(std::move(headers)),
      type_(field(problem_, "type", "about:blank")),
      title_(field(problem_, "title", "")),
      detail_(field(problem_, "detail", "")) {}

std::string ApiError::slug() const {
  auto colon = type_.rfind(':');
  return colon == std::string::npos ? type_ : type_.substr(colon + 1);
}

std::optional<double> ApiError::retryAfter() const {
  auto it = headers_.find("retry-after");
  if (it == headers_.end()) return std::nullopt;
  char* end = nullptr;
  double value = std::strtod(it->second.c_str(), &end);
  if (end == it->second.c_str()) return std::nullopt;
  return value;
}

StreamError::StreamError(const std::string& message, nlohmann::json problem)
    : Error(message), problem_(std::move(problem)) {}

JobFailedError::JobFailedError(nlohmann::json job)
    : Error("job " + field(job, "id", "?") + " failed: " +
            field(job.is_object() && job.contains("error") && job["error"].is_object()
                      ? job["error"]
                      : nlohmann::json::object(),
                  "detail", "unknown error")),
      job_(std::move(job)),
      problem_(job_.is_object() && job_.contains("error") && job_["error"].is_object()
                   ? job_["error"]
                   : nlohmann::json::object()) {}

}  // namespace cleave
