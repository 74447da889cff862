#pragma once
//! Thin RAII layer over the HDF5 C API for the snapshot and checkpoint writers: owned handles,
//! errors as std::runtime_error naming the file, typed attributes, and row-block datasets that
//! every rank of a communicator writes collectively (its rows at an offset, MPI-IO).
//!
//! A file of one process (no communicator, or one of a single rank) is built in memory (HDF5's
//! core driver, no backing store) and written out by close() with plain POSIX calls: HDF5 never
//! meets a failing write, so a full disk is a WriteError naming the file and the OS reason, never
//! a half-closed HDF5 file (HDF5 1.10 crashes closing one at exit). The price: the file's size
//! in memory while it is written, once (the driver's buffer is polydem's, through HDF5's file
//! image callbacks, and close() writes it as it is: no second copy). HDF5's own error printing
//! is off (errors become exceptions).
//!
//! Included by .cpp files only: hdf5.h never reaches code that nvcc compiles for the device.
#include <hdf5.h>
#include <mpi.h>

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace polydem::app::h5 {

//! An owned HDF5 identifier, closed with the matching H5*close on destruction.
class Handle {
 public:
  Handle() = default;
  explicit Handle(hid_t id) : id_(id) {}
  ~Handle() { reset(); }
  Handle(Handle&& other) noexcept : id_(other.id_) { other.id_ = -1; }
  Handle& operator=(Handle&& other) noexcept {
    if (this != &other) {
      reset();
      id_ = other.id_;
      other.id_ = -1;
    }
    return *this;
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  hid_t get() const { return id_; }
  operator hid_t() const { return id_; }
  void reset();
  //! Gives up ownership without closing.
  hid_t release() {
    const hid_t id = id_;
    id_ = -1;
    return id;
  }

 private:
  hid_t id_ = -1;
};

//! Silences HDF5's own error printing while alive (errors become exceptions instead).
class QuietErrors {
 public:
  QuietErrors();
  ~QuietErrors();
  QuietErrors(const QuietErrors&) = delete;
  QuietErrors& operator=(const QuietErrors&) = delete;

 private:
  H5E_auto2_t function_ = nullptr;
  void* data_ = nullptr;
};

//! An open HDF5 file and the name used in messages.
class File {
 public:
  //! Creates (truncates) `path`. With a communicator of more than one rank the file is opened
  //! with the MPI-IO driver and every call below is collective over it; otherwise it is built in
  //! memory and written to `path` by close(). `shown`: the name for messages (the final name of
  //! a temporary `path`; default `path`).
  static File create(const std::string& path, MPI_Comm comm, const std::string& shown = "");
  //! Opens `path` read-only on this process alone; throws naming the file when it is missing
  //! or not a readable HDF5 file (truncated, overwritten).
  static File open_read(const std::string& path);

  hid_t id() const { return file_.get(); }
  const std::string& path() const { return path_; }
  bool parallel() const { return parallel_; }
  //! Dataset transfer properties: collective MPI-IO when parallel, default otherwise.
  hid_t transfer() const { return parallel_ ? transfer_.get() : H5P_DEFAULT; }
  //! Flushes to the file system and closes (collective when parallel). Every group and dataset
  //! handle of the file must be closed before. A file built in memory is written to its path
  //! here; on failure the partial file is removed and WriteError names it and the OS reason.
  void close();

  //! Creates the group `name` (may be nested: "a/b" needs "a" first).
  Handle create_group(const std::string& name) const;
  Handle open_group(const std::string& name) const;
  bool has(const std::string& name) const;

  [[noreturn]] void fail(const std::string& what) const;
  //! After a collective call: every rank learns whether it succeeded on all (parallel files;
  //! a failure on one rank alone would leave the others waiting in the next collective), and
  //! all throw together when not. Serial files: fail(what) when !ok.
  void check(bool ok, const std::string& what) const;

  //! The core driver's memory (in-memory files): allocated and grown through HDF5's file image
  //! callbacks, so that close() writes the bytes HDF5 holds instead of a copy of them.
  struct Image;

  File();
  File(File&&) noexcept;
  File& operator=(File&&) noexcept;
  //! A parallel file whose write failed is not closed (H5Fclose is collective and would write
  //! again); the run ends (MPI_Abort) after such an error anyway.
  ~File();

 private:
  std::string path_, shown_;
  Handle file_, transfer_;
  MPI_Comm comm_ = MPI_COMM_NULL;
  bool parallel_ = false, in_memory_ = false;
  mutable bool failed_ = false;
  std::unique_ptr<Image> image_;
};

// Attributes on a file or group (collective when parallel: every rank passes the same value).
void write_attribute(const File& f, hid_t object, const std::string& name, double value);
void write_attribute(const File& f, hid_t object, const std::string& name, std::int64_t value);
void write_attribute(const File& f, hid_t object, const std::string& name, const std::array<double, 3>& value);
void write_attribute(const File& f, hid_t object, const std::string& name, const std::string& value);
double read_double_attribute(const File& f, hid_t object, const std::string& name);
std::int64_t read_int_attribute(const File& f, hid_t object, const std::string& name);
std::array<double, 3> read_vec3_attribute(const File& f, hid_t object, const std::string& name);
std::string read_string_attribute(const File& f, hid_t object, const std::string& name);

//! Where this rank's rows go in a dataset of rows from every rank, in rank order.
struct RowBlock {
  std::int64_t offset = 0;  //!< first global row of this rank (exclusive scan of the counts)
  std::int64_t count = 0;   //!< rows of this rank
  std::int64_t total = 0;   //!< rows of all ranks
};
//! Offsets by MPI_Exscan and the total by MPI_Allreduce over `comm` (collective).
RowBlock row_block(std::int64_t local_rows, MPI_Comm comm);

//! Dataset `name` in `group` of block.total × columns elements (columns = 1: one dimension);
//! this rank writes its block.count rows (row-major) at block.offset. Collective when parallel.
void write_rows(const File& f, hid_t group, const std::string& name, const RowBlock& block, int columns,
                const double* data);
void write_rows(const File& f, hid_t group, const std::string& name, const RowBlock& block, int columns,
                const std::int64_t* data);
void write_rows(const File& f, hid_t group, const std::string& name, const RowBlock& block, int columns,
                const std::int32_t* data);
//! A dataset of `total` × `columns` elements written block by block (serial files only): what
//! lets a writer stream a large array from its Views through a small buffer.
class RowSink {
 public:
  RowSink(const File& f, hid_t group, const std::string& name, std::int64_t total, int columns, hid_t type);
  //! Rows [offset, offset + count), row-major.
  void write(std::int64_t offset, std::int64_t count, const void* data);

 private:
  const File* file_;
  std::string name_;
  Handle dataset_;
  std::int64_t total_;
  int columns_;
  hid_t type_;
};

//! Variable-length strings, one per row (serial files only).
void write_strings(const File& f, hid_t group, const std::string& name, const std::vector<std::string>& values);

//! The whole dataset `name` of `group`, which must have `columns` columns (1: one dimension).
//! Throws naming the file and dataset when it is missing, of another shape, or unreadable.
std::vector<double> read_doubles(const File& f, hid_t group, const std::string& name, int columns);
std::vector<std::int64_t> read_int64s(const File& f, hid_t group, const std::string& name, int columns);
std::vector<int> read_ints(const File& f, hid_t group, const std::string& name, int columns);
std::vector<std::string> read_strings(const File& f, hid_t group, const std::string& name);

//! Atomic appearance of a file that several ranks write: the temporary name every rank of
//! `comm` uses for `path` (rank 0's process id in it), and, after all ranks closed it, the
//! publication: barrier, rank 0 fsyncs the file, renames it over `path` and fsyncs the
//! directory; every rank throws (WriteError, with the OS reason) if that failed. MPI_COMM_NULL:
//! this process alone.
std::string temporary_name(const std::string& path, MPI_Comm comm);
void publish(const std::string& temporary, const std::string& path, MPI_Comm comm);

//! Rows of dataset `name` (its first dimension).
std::int64_t dataset_rows(const File& f, hid_t group, const std::string& name);

}  // namespace polydem::app::h5
