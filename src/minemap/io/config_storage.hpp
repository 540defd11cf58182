#pragma once
// Opening a YAML or JSON configuration with OpenCV's FileStorage, guarded: its parser throws
// std::length_error on some corrupt files, recurses without bound on deep nesting and loops
// forever on a YAML line that is no "key: value" after an indented map, on an unclosed "{" and
// on unterminated quotes (found fuzzing), so such files are refused, as InputError naming file
// and line, before it sees them. A heuristic guard: fuzzing may find further parser loops.

#include <filesystem>
#include <opencv2/core.hpp>
#include <string>

namespace minemap::io {

// Opens `storage` for reading; `what` names the file's role in messages ("vehicle file").
void open_config_storage(cv::FileStorage& storage, const std::filesystem::path& file,
                         const std::string& what);

}  // namespace minemap::io
