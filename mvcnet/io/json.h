// A JSON value built in code and written with proper escaping (reports, summaries,
// metrics.jsonl). Objects keep their keys in insertion order; non-finite numbers are
// written as null, since JSON has no NaN.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <variant>
#include <vector>

namespace mvcnet::io {

class Json {
 public:
  Json() : v_(nullptr) {}
  Json(std::nullptr_t) : v_(nullptr) {}
  Json(bool b) : v_(b) {}
  Json(int i) : v_(int64_t(i)) {}
  Json(int64_t i) : v_(i) {}
  Json(double d) : v_(d) {}
  Json(const char* s) : v_(std::string(s)) {}
  Json(std::string s) : v_(std::move(s)) {}
  template <class T>
  Json(const std::optional<T>& o) : Json() {
    if (o) *this = Json(*o);
  }
  template <class T>
  Json(const std::vector<T>& values) : v_(Array{}) {
    for (const auto& x : values) push(Json(x));
  }
  static Json object() {
    Json j;
    j.v_ = Object{};
    return j;
  }
  static Json array() {
    Json j;
    j.v_ = Array{};
    return j;
  }
  Json& set(const std::string& key, Json value);  // on an object
  Json& push(Json value);                         // on an array
  // indent < 0: one line; otherwise pretty-printed with that many spaces.
  std::string dump(int indent = -1) const;

 private:
  using Object = std::vector<std::pair<std::string, Json>>;
  using Array = std::vector<Json>;
  void write(std::string& out, int indent, int depth) const;
  std::variant<std::nullptr_t, bool, int64_t, double, std::string, Array, Object> v_;
};

std::string json_escape(const std::string& s);  // with the surrounding quotes

}  // namespace mvcnet::io
