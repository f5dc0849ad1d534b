// Writes a file under a temporary name beside it and renames it into place on commit(), so that a
// reader (or a user looking at the directory) never sees a half-written output file. SIGINT and
// SIGTERM remove the temporary too (mesher/output/removal_on_signal.h).
#pragma once

#include <memory>
#include <ostream>
#include <string>

namespace labelmesh {

class AtomicFile {
public:
  // Creates "<filename>.tmp-XXXXXX" in the directory of filename; throws Error("cannot write
  // <filename>: <reason>") if that is not possible.
  explicit AtomicFile(const std::string& filename);

  // Removes the temporary file unless commit() succeeded.
  ~AtomicFile();

  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  // Binary stream with a 1 MiB buffer; write through it, then call commit().
  std::ostream& stream() { return *stream_; }

  const std::string& filename() const { return filename_; }

  // Flushes, checks that every byte reached the file, syncs and closes it and renames it to the
  // final name. Throws Error with the reason of the first failed write (the temporary file is
  // then removed).
  void commit();

private:
  // A streambuf on the file descriptor that remembers the errno of the first failed write, which
  // std::ofstream would lose.
  class FileBuffer;

  [[noreturn]] void fail(const std::string& reason);

  std::string filename_;
  std::string temp_name_;
  int fd_ = -1;
  std::unique_ptr<FileBuffer> buffer_;
  std::unique_ptr<std::ostream> stream_;
  bool committed_ = false;
  int signal_handle_ = -1; // the temporary, removed if the process is interrupted
};

} // namespace labelmesh
