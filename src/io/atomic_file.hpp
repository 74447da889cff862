#pragma once
//! A file that appears under its final name only when complete: written to "NAME.tmp.PID",
//! flushed and fsync'ed, then renamed over NAME (rename is atomic on POSIX file systems), so a
//! crash or SIGTERM mid-write leaves the previous version intact.
#include <fstream>
#include <string>

namespace polydem::app {

class AtomicFile {
 public:
  explicit AtomicFile(std::string path);
  ~AtomicFile();  //!< without commit(), removes the temporary file
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  std::ostream& stream() { return out_; }
  void commit();  //!< flush, fsync, rename; throws std::runtime_error on any failure

 private:
  std::string path_, temporary_;
  std::ofstream out_;
  bool committed_ = false;
};

}  // namespace polydem::app
