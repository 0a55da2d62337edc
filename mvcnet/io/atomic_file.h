#pragma once

#include <functional>
#include <string>

namespace mvcnet::io {

// Calls write(temp_path) to produce the file next to `path`, then renames it over
// `path`, so readers never see a half-written output. On any exception the temporary
// file is removed and the exception propagates; `path` is untouched.
void write_atomically(const std::string& path,
                      const std::function<void(const std::string&)>& write);

// A text file, atomically; errors name the file.
void write_text_atomically(const std::string& path, const std::string& text);

}  // namespace mvcnet::io
