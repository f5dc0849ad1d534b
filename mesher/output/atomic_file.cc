#include "mesher/output/atomic_file.h"

#include "mesher/core/types.h"
#include "mesher/output/removal_on_signal.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <random>
#include <streambuf>
#include <vector>

namespace labelmesh {

namespace {

std::string random_suffix() {
  static constexpr char alphabet[] =
      "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789";
  static thread_local std::mt19937_64 engine{std::random_device{}()};
  std::uniform_int_distribution<int> pick(0, sizeof(alphabet) - 2);
  std::string suffix(6, 'x');
  for (char& c : suffix)
    c = alphabet[pick(engine)];
  return suffix;
}

} // namespace

class AtomicFile::FileBuffer : public std::streambuf {
public:
  explicit FileBuffer(int fd) : fd_(fd), data_(std::size_t(1) << 20) {
    setp(data_.data(), data_.data() + data_.size());
  }

  // errno of the first failed write, 0 if none failed.
  int error() const { return error_; }

protected:
  int_type overflow(int_type c) override {
    if (!drain())
      return traits_type::eof();
    if (!traits_type::eq_int_type(c, traits_type::eof())) {
      *pptr() = traits_type::to_char_type(c);
      pbump(1);
    }
    return traits_type::not_eof(c);
  }

  std::streamsize xsputn(const char* s, std::streamsize n) override {
    if (n <= epptr() - pptr()) {
      std::memcpy(pptr(), s, static_cast<std::size_t>(n));
      pbump(static_cast<int>(n));
      return n;
    }
    // Large blocks bypass the buffer.
    if (!drain() || !write_all(s, static_cast<std::size_t>(n)))
      return 0;
    return n;
  }

  int sync() override { return drain() ? 0 : -1; }

private:
  bool drain() {
    const bool ok = write_all(pbase(), static_cast<std::size_t>(pptr() - pbase()));
    setp(data_.data(), data_.data() + data_.size());
    return ok;
  }

  bool write_all(const char* s, std::size_t n) {
    if (error_ != 0)
      return false;
    while (n > 0) {
      const ssize_t written = ::write(fd_, s, n);
      if (written < 0) {
        if (errno == EINTR)
          continue;
        error_ = errno;
        return false;
      }
      s += written;
      n -= static_cast<std::size_t>(written);
    }
    return true;
  }

  int fd_;
  int error_ = 0;
  std::vector<char> data_;
};

AtomicFile::AtomicFile(const std::string& filename) : filename_(filename) {
  // O_EXCL makes the name ours; 0666 lets the umask decide the final permissions, as for any
  // ordinary file (mkstemp would leave 0600).
  for (int attempt = 0; attempt < 100 && fd_ < 0; ++attempt) {
    temp_name_ = filename_ + ".tmp-" + random_suffix();
    // Registered before it exists: a signal between open and registration would leave it.
    signal_handle_ = remove_on_signal(temp_name_);
    fd_ = ::open(temp_name_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd_ < 0) {
      forget_file(signal_handle_);
      signal_handle_ = -1;
    }
    if (fd_ < 0 && errno != EEXIST)
      break;
  }
  if (fd_ < 0) {
    const int error = errno;
    temp_name_.clear();
    throw Error("cannot write " + filename_ + ": " + std::strerror(error));
  }
  buffer_ = std::make_unique<FileBuffer>(fd_);
  stream_ = std::make_unique<std::ostream>(buffer_.get());
}

AtomicFile::~AtomicFile() {
  if (fd_ >= 0)
    ::close(fd_);
  if (!committed_ && !temp_name_.empty())
    std::remove(temp_name_.c_str());
  forget_file(signal_handle_);
}

void AtomicFile::fail(const std::string& reason) {
  if (fd_ >= 0)
    ::close(fd_);
  fd_ = -1;
  std::remove(temp_name_.c_str());
  temp_name_.clear();
  forget_file(signal_handle_);
  signal_handle_ = -1;
  throw Error("cannot write " + filename_ + ": " + reason);
}

void AtomicFile::commit() {
  if (committed_)
    return;
  if (fd_ < 0)
    throw Error("cannot write " + filename_ + ": the file was abandoned after an error");

  stream_->flush();
  if (buffer_->error() != 0)
    fail(std::strerror(buffer_->error()));
  if (!*stream_)
    fail("write error");

  // Without the sync a crash right after the rename could leave an empty file under the final
  // name.
  if (::fsync(fd_) != 0)
    fail(std::strerror(errno));
  const int fd = fd_;
  fd_ = -1;
  if (::close(fd) != 0)
    fail(std::strerror(errno));

  if (std::rename(temp_name_.c_str(), filename_.c_str()) != 0)
    fail(std::strerror(errno));
  committed_ = true;
  forget_file(signal_handle_);
  signal_handle_ = -1;
}

} // namespace labelmesh
