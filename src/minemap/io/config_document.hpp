#pragma once
// Configuration files (camera rigs, vehicles) read into a JSON document. JSON goes through
// nlohmann_json; YAML through a reader of our own for the subset configuration files use:
// block maps and sequences by indentation, flow [..] and {..} (which may span lines, as
// OpenCV's FileStorage writes long lists), plain, single- and double-quoted scalars,
// comments, the %YAML directive and the --- / ... document markers. Not supported, and
// refused with the line: anchors, aliases, tags, block scalars (| >), multi-line plain or
// quoted scalars, a second document. The reader is linear in the file's size, and nesting
// deeper than 32 levels is refused; OpenCV's FileStorage, which read these files before,
// loops forever on some malformed YAML (found fuzzing, docs/hardening.md).

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

namespace minemap::io {

// The file's document (.yaml/.yml: the YAML subset, anything else: JSON). Throws InputError
// naming the file (and the line, for YAML) and starting "cannot parse <what>" when the text
// is malformed; `what` names the file's role ("vehicle file").
[[nodiscard]] nlohmann::json read_config_document(const std::filesystem::path& file,
                                                  const std::string& what);

// The YAML subset of a text; `file` and `what` only name it in errors.
[[nodiscard]] nlohmann::json parse_config_yaml(std::string_view text,
                                               const std::filesystem::path& file,
                                               const std::string& what);

}  // namespace minemap::io
