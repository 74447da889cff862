#include "io/atomic_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <system_error>

namespace polydem::app {

std::string os_reason(int err) { return err == 0 ? std::string("unknown error") : std::string(std::strerror(err)); }

void throw_write_error(const std::string& action, const std::string& path, int err) {
  throw WriteError("cannot " + action + " '" + path + "': " + os_reason(err));
}

namespace {

//! Writes all of [data, data + size) to fd; 0 or the errno of the failed write.
int write_all(int fd, const char* data, std::size_t size) {
  while (size > 0) {
    const ssize_t n = ::write(fd, data, size);
    if (n < 0) {
      if (errno == EINTR) continue;
      return errno;
    }
    if (n == 0) return EIO;
    data += n;
    size -= static_cast<std::size_t>(n);
  }
  return 0;
}

int open_for_writing(const std::string& path) {
  int fd;
  do fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  while (fd < 0 && errno == EINTR);
  return fd;
}

}  // namespace

void write_whole_file(const std::string& path, const void* data, std::size_t size, const std::string& shown) {
  const int fd = open_for_writing(path);
  if (fd < 0) throw_write_error("create", shown, errno);
  struct stat what {};
  const bool regular = ::fstat(fd, &what) == 0 && S_ISREG(what.st_mode);
  int err = write_all(fd, static_cast<const char*>(data), size);
  if (err == 0 && ::fsync(fd) != 0 && errno != EINVAL && errno != EROFS) err = errno;
  if (::close(fd) != 0 && err == 0) err = errno;
  if (err != 0) {
    if (regular) ::unlink(path.c_str());  // a partial file; never a device such as /dev/full
    throw_write_error("write", shown, err);
  }
}

void create_output_directory(const std::string& directory) {
  std::error_code ec;
  std::filesystem::create_directories(directory, ec);
  if (!ec && !std::filesystem::is_directory(directory, ec)) ec = std::make_error_code(std::errc::not_a_directory);
  if (ec) throw WriteError("cannot create the output directory '" + directory + "': " + ec.message());
}

AtomicFile::Buffer::Buffer(int fd) : fd_(fd), buffer_(1 << 16) { setp(buffer_.data(), buffer_.data() + buffer_.size()); }

bool AtomicFile::Buffer::flush_all() {
  if (error_ != 0) return false;
  const std::size_t pending = static_cast<std::size_t>(pptr() - pbase());
  if (pending > 0) error_ = fd_ < 0 ? EBADF : write_all(fd_, pbase(), pending);
  setp(buffer_.data(), buffer_.data() + buffer_.size());
  return error_ == 0;
}

AtomicFile::Buffer::int_type AtomicFile::Buffer::overflow(int_type c) {
  if (!flush_all()) return traits_type::eof();
  if (!traits_type::eq_int_type(c, traits_type::eof())) {
    *pptr() = traits_type::to_char_type(c);
    pbump(1);
  }
  return traits_type::not_eof(c);
}

AtomicFile::AtomicFile(std::string path)
    : path_(std::move(path)), temporary_(path_ + ".tmp." + std::to_string(::getpid())),
      fd_(open_for_writing(temporary_)), buffer_(fd_), out_(&buffer_) {
  if (fd_ < 0) throw_write_error("create", temporary_, errno);
}

AtomicFile::~AtomicFile() {
  if (fd_ >= 0) ::close(fd_);
  if (!committed_) ::unlink(temporary_.c_str());
}

void AtomicFile::commit() {
  out_.flush();
  int err = buffer_.flush_all() ? 0 : buffer_.error();
  if (err == 0 && !out_) err = EIO;
  if (err == 0 && ::fsync(fd_) != 0 && errno != EINVAL && errno != EROFS) err = errno;
  const int fd = fd_;
  fd_ = -1;
  if (::close(fd) != 0 && err == 0) err = errno;
  if (err != 0) throw_write_error("write", path_, err);  // the destructor removes the temporary
  if (std::rename(temporary_.c_str(), path_.c_str()) != 0)
    throw WriteError("cannot rename '" + temporary_ + "' to '" + path_ + "': " + os_reason(errno));
  committed_ = true;
}

}  // namespace polydem::app
