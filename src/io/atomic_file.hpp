#pragma once
//! A file that appears under its final name only when complete: written to "NAME.tmp.PID",
//! flushed and fsync'ed, then renamed over NAME (rename is atomic on POSIX file systems), so a
//! crash or SIGTERM mid-write leaves the previous version intact. Also WriteError, what every
//! writer of src/io throws when the OS refuses a write: the file and the OS reason (strerror).
#include <cstddef>
#include <ostream>
#include <stdexcept>
#include <streambuf>
#include <string>
#include <vector>

namespace polydem::app {

//! A write the OS refused (full disk, file size limit, permissions, a name too long...). The
//! message names the file and the OS reason: "cannot write 'out/final.data': No space left on device".
struct WriteError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

//! Whether a parallel HDF5 file whose write failed was abandoned open (io/hdf5_io.hpp, File):
//! HDF5 would close it inside MPI_Finalize and crash, so such a process ends by MPI_Abort.
bool parallel_hdf5_file_left_open();

//! strerror(err), or "unknown error" for 0.
std::string os_reason(int err);
//! Throws WriteError("cannot ACTION 'PATH': strerror(err)"); action e.g. "write", "create".
[[noreturn]] void throw_write_error(const std::string& action, const std::string& path, int err);

//! Writes `size` bytes to `path` (created or truncated), then fsyncs; on any failure the file is
//! removed (if a regular file: never a device) and WriteError names `shown` (the file the caller means, e.g. the final name of a
//! temporary) and the OS reason.
void write_whole_file(const std::string& path, const void* data, std::size_t size, const std::string& shown);

//! Creates `directory` and its parents as needed; throws WriteError naming it and the OS reason
//! ("cannot create the output directory 'out/x': Permission denied").
void create_output_directory(const std::string& directory);

class AtomicFile {
 public:
  explicit AtomicFile(std::string path);  //!< throws WriteError when the temporary cannot be created
  ~AtomicFile();  //!< without commit(), removes the temporary file
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  std::ostream& stream() { return out_; }
  void commit();  //!< flush, fsync, rename; throws WriteError (file and OS reason) on any failure

 private:
  //! Buffered output to a file descriptor that keeps the errno of the first failed write.
  class Buffer : public std::streambuf {
   public:
    explicit Buffer(int fd);
    bool flush_all();  //!< false (and error() set) when a write failed
    int error() const { return error_; }

   protected:
    int_type overflow(int_type c) override;
    int sync() override { return flush_all() ? 0 : -1; }

   private:
    int fd_;
    int error_ = 0;
    std::vector<char> buffer_;
  };

  std::string path_, temporary_;
  int fd_ = -1;
  Buffer buffer_;
  std::ostream out_;
  bool committed_ = false;
};

}  // namespace polydem::app
