#pragma once
// An output folder written as a whole: the files go to a staging folder beside it and are moved
// into place only when the command has succeeded, so that a failure leaves no partial output
// and a previous output as it was.

#include <filesystem>

namespace minemap::io {

class StagedFolder {
 public:
  // Refuses (InputError) a destination that exists and is not a folder.
  explicit StagedFolder(std::filesystem::path destination);
  StagedFolder(const StagedFolder&) = delete;
  StagedFolder& operator=(const StagedFolder&) = delete;
  ~StagedFolder();  // without commit(): removes the staging folder and what is in it

  // Where to write: the staging folder, laid out as the destination will be.
  [[nodiscard]] const std::filesystem::path& path() const { return staging_; }
  // Moves every staged file into the destination (replacing files of the same name, keeping
  // the others; a destination that did not exist is the staging folder renamed), then syncs.
  void commit();

 private:
  std::filesystem::path destination_;
  std::filesystem::path staging_;
  bool committed_ = false;
};

}  // namespace minemap::io
