// Formats numbers with std::to_chars into a large in-memory chunk that is written to a stream when
// full: several times faster than operator<< on an ostream, which matters for 20 million cells.
#pragma once

#include <charconv>
#include <cstdint>
#include <cstring>
#include <ostream>
#include <string_view>
#include <type_traits>
#include <vector>

namespace labelmesh::internal {

class TextBuffer {
public:
  explicit TextBuffer(std::ostream& out, std::size_t capacity = std::size_t(1) << 22)
      : out_(out), data_(capacity) {}

  // Only flushes into the stream; the owner (an AtomicFile) checks the stream state on commit.
  ~TextBuffer() { flush(); }

  TextBuffer(const TextBuffer&) = delete;
  TextBuffer& operator=(const TextBuffer&) = delete;

  TextBuffer& operator<<(std::string_view text) {
    write(text.data(), text.size());
    return *this;
  }

  TextBuffer& operator<<(const char* text) { return *this << std::string_view(text); }

  TextBuffer& operator<<(char c) {
    reserve(1);
    data_[size_++] = c;
    return *this;
  }

  template <typename Integer,
            std::enable_if_t<std::is_integral_v<Integer> && !std::is_same_v<Integer, char> &&
                                 !std::is_same_v<Integer, bool>,
                             int> = 0>
  TextBuffer& operator<<(Integer value) {
    reserve(24);
    size_ =
        std::to_chars(data_.data() + size_, data_.data() + data_.size(), value).ptr - data_.data();
    return *this;
  }

  // Shortest text that reads back as exactly the same double.
  TextBuffer& operator<<(double value) {
    reserve(32);
    size_ =
        std::to_chars(data_.data() + size_, data_.data() + data_.size(), value).ptr - data_.data();
    return *this;
  }

  // Raw bytes, for binary formats.
  void write(const void* bytes, std::size_t n) {
    if (n > data_.size()) {
      flush();
      out_.write(static_cast<const char*>(bytes), static_cast<std::streamsize>(n));
      return;
    }
    reserve(n);
    std::memcpy(data_.data() + size_, bytes, n);
    size_ += n;
  }

  template <typename T>
  void write_binary(const T& value) {
    static_assert(std::is_trivially_copyable_v<T>);
    write(&value, sizeof(T));
  }

  void flush() {
    if (size_ > 0)
      out_.write(data_.data(), static_cast<std::streamsize>(size_));
    size_ = 0;
  }

private:
  void reserve(std::size_t n) {
    if (size_ + n > data_.size())
      flush();
  }

  std::ostream& out_;
  std::vector<char> data_;
  std::size_t size_ = 0;
};

} // namespace labelmesh::internal
