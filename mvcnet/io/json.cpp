#include "mvcnet/io/json.h"

#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace mvcnet::io {

std::string json_escape(const std::string& s) {
  std::string out = "\"";
  for (const unsigned char c : s) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\r':
        out += "\\r";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        if (c < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", c);
          out += buf;
        } else {
          out += char(c);
        }
    }
  }
  return out + "\"";
}

Json& Json::set(const std::string& key, Json value) {
  auto* o = std::get_if<Object>(&v_);
  if (!o) throw std::logic_error("Json::set on a value that is not an object");
  for (auto& kv : *o)
    if (kv.first == key) {
      kv.second = std::move(value);
      return *this;
    }
  o->emplace_back(key, std::move(value));
  return *this;
}

Json& Json::push(Json value) {
  auto* a = std::get_if<Array>(&v_);
  if (!a) throw std::logic_error("Json::push on a value that is not an array");
  a->push_back(std::move(value));
  return *this;
}

std::string Json::dump(int indent) const {
  std::string out;
  write(out, indent, 0);
  return out;
}

void Json::write(std::string& out, int indent, int depth) const {
  const auto newline = [&](int d) {
    if (indent >= 0) out += "\n" + std::string(size_t(indent * d), ' ');
  };
  if (std::holds_alternative<std::nullptr_t>(v_)) {
    out += "null";
  } else if (const bool* b = std::get_if<bool>(&v_)) {
    out += *b ? "true" : "false";
  } else if (const int64_t* i = std::get_if<int64_t>(&v_)) {
    out += std::to_string(*i);
  } else if (const double* d = std::get_if<double>(&v_)) {
    if (!std::isfinite(*d)) {
      out += "null";
    } else {
      char buf[32];
      std::snprintf(buf, sizeof buf, "%.10g", *d);
      out += buf;
    }
  } else if (const std::string* s = std::get_if<std::string>(&v_)) {
    out += json_escape(*s);
  } else if (const Array* a = std::get_if<Array>(&v_)) {
    // Arrays of scalars stay on one line even when pretty-printing.
    bool flat = true;
    for (const auto& e : *a)
      flat = flat && !std::holds_alternative<Array>(e.v_) && !std::holds_alternative<Object>(e.v_);
    out += "[";
    for (size_t k = 0; k < a->size(); ++k) {
      if (k) out += flat || indent < 0 ? ", " : ",";
      if (!flat) newline(depth + 1);
      (*a)[k].write(out, indent, depth + 1);
    }
    if (!flat && !a->empty()) newline(depth);
    out += "]";
  } else {
    const Object& o = std::get<Object>(v_);
    out += "{";
    for (size_t k = 0; k < o.size(); ++k) {
      if (k) out += indent < 0 ? ", " : ",";
      newline(depth + 1);
      out += json_escape(o[k].first) + ": ";
      o[k].second.write(out, indent, depth + 1);
    }
    if (!o.empty()) newline(depth);
    out += "}";
  }
}

}  // namespace mvcnet::io
