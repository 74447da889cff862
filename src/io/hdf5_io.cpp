#include "io/hdf5_io.hpp"

#include <fcntl.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <stdexcept>

#include "io/atomic_file.hpp"

namespace polydem::app::h5 {

void Handle::reset() {
  if (id_ < 0) return;
  switch (H5Iget_type(id_)) {
    case H5I_FILE: H5Fclose(id_); break;
    case H5I_GROUP: H5Gclose(id_); break;
    case H5I_DATASET: H5Dclose(id_); break;
    case H5I_DATASPACE: H5Sclose(id_); break;
    case H5I_DATATYPE: H5Tclose(id_); break;
    case H5I_ATTR: H5Aclose(id_); break;
    case H5I_GENPROP_LST: H5Pclose(id_); break;
    default: break;
  }
  id_ = -1;
}

QuietErrors::QuietErrors() {
  H5Eget_auto2(H5E_DEFAULT, &function_, &data_);
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
}
QuietErrors::~QuietErrors() { H5Eset_auto2(H5E_DEFAULT, function_, data_); }

namespace {

//! HDF5's own printing of its error stack, off once for the process: polydem reports each error
//! once, as an exception naming the file.
void silence_hdf5_errors() {
  static const bool silenced = H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr) >= 0;
  (void)silenced;
}

herr_t find_reason(unsigned, const H5E_error2_t* e, void* data) {
  auto* reason = static_cast<std::string*>(data);
  if (!e || !e->desc) return 0;
  // The MPI-IO driver records the MPI error string (a candidate, unless an OS word follows).
  if (e->min_num == H5E_MPIERRSTR && reason->empty()) *reason = e->desc;
  // The POSIX drivers put "errno = 28, error message = 'No space left on device'" in the text.
  const std::string desc = e->desc;
  const auto at = desc.find("error message = '");
  if (at != std::string::npos) {
    const auto from = at + 17, to = desc.find('\'', from);
    *reason = desc.substr(from, to == std::string::npos ? std::string::npos : to - from);
    return 1;  // the first (innermost) such entry is the OS's word
  }
  return 0;
}

//! The OS reason recorded on HDF5's error stack, if any (then the stack is cleared).
std::string hdf5_reason() {
  std::string reason;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, find_reason, &reason);
  H5Eclear2(H5E_DEFAULT);
  return reason;
}

}  // namespace

namespace {
bool parallel_file_abandoned = false;
}


//! The core driver's buffer of an in-memory file. HDF5 copies the access property list (and with
//! it `udata`, through udata_copy): every copy points at this one record, which the File owns.
struct File::Image {
  void* data = nullptr;
  std::size_t size = 0;
};

namespace {
void* image_malloc(std::size_t size, H5FD_file_image_op_t, void* udata) {
  auto* image = static_cast<File::Image*>(udata);
  void* p = std::malloc(size > 0 ? size : 1);
  if (p) {
    image->data = p;
    image->size = size;
  }
  return p;
}
void* image_memcpy(void* dest, const void* src, std::size_t size, H5FD_file_image_op_t, void*) {
  return std::memcpy(dest, src, size);
}
void* image_realloc(void* ptr, std::size_t size, H5FD_file_image_op_t, void* udata) {
  auto* image = static_cast<File::Image*>(udata);
  void* p = std::realloc(ptr, size > 0 ? size : 1);
  if (p) {
    image->data = p;
    image->size = size;
  }
  return p;
}
herr_t image_free(void* ptr, H5FD_file_image_op_t, void* udata) {
  auto* image = static_cast<File::Image*>(udata);
  if (ptr && ptr == image->data) {
    image->data = nullptr;
    image->size = 0;
  }
  std::free(ptr);
  return 0;
}
void* image_udata_copy(void* udata) { return udata; }
herr_t image_udata_free(void*) { return 0; }
}  // namespace

File::File() = default;
File::File(File&&) noexcept = default;
File& File::operator=(File&&) noexcept = default;

File::~File() {
  if (parallel_ && failed_) {
    // Closing would run the collective flush that failed; the handle is abandoned, and HDF5
    // would close it at MPI_Finalize (a crash): the process must end by MPI_Abort.
    parallel_file_abandoned = true;
    transfer_.release();
    file_.release();
  }
}

//! MPI-IO keeps no errno (Open MPI's ompio says nothing, ROMIO "MPI_ERR_IO"): after a failed
//! write to `path`, the likely OS reason by looking: a file size limit reached (EFBIG), no space
//! left on its file system (ENOSPC), a directory not writable; 0 when none of these shows.
static int probe_write_failure(const std::string& path, hid_t id) {
  struct rlimit limit {};
  struct stat file {};
  haddr_t needed = 0;  // the size HDF5 means the file to have
  if (id < 0 || H5Fget_eoa(id, &needed) < 0) needed = 0;
  if (::getrlimit(RLIMIT_FSIZE, &limit) == 0 && limit.rlim_cur != RLIM_INFINITY &&
      ((::stat(path.c_str(), &file) == 0 && static_cast<rlim_t>(file.st_size) >= limit.rlim_cur) ||
       static_cast<rlim_t>(needed) > limit.rlim_cur))
    return EFBIG;
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  const std::string directory = parent.empty() ? std::string(".") : parent.string();
  struct statvfs fs {};
  if (::statvfs(directory.c_str(), &fs) == 0 && fs.f_bavail == 0) return ENOSPC;
  if (::access(directory.c_str(), W_OK) != 0) return errno;
  return 0;
}

void File::check(bool ok, const std::string& what) const {
  if (!parallel_) {
    if (!ok) fail(what);
    return;
  }
  int mine = ok ? 1 : 0, all = 0;
  MPI_Allreduce(&mine, &all, 1, MPI_INT, MPI_MIN, comm_);
  if (all == 0) {
    failed_ = true;
    // Every rank says why (whichever prints first may end the others with MPI_Abort).
    int err = probe_write_failure(path_, file_.get());
    MPI_Allreduce(MPI_IN_PLACE, &err, 1, MPI_INT, MPI_MAX, comm_);
    std::string reason = hdf5_reason();
    if (err != 0) reason = os_reason(err) + (reason.empty() ? "" : " (" + reason + ")");
    if (ok) reason += std::string(reason.empty() ? "" : " ") + "(failed on another rank)";
    throw std::runtime_error("HDF5 file '" + shown_ + "': " + what + (reason.empty() ? "" : ": " + reason));
  }
}

void File::fail(const std::string& what) const {
  if (parallel_) failed_ = true;
  const std::string reason = hdf5_reason();
  const std::string& name = shown_.empty() ? path_ : shown_;
  throw std::runtime_error("HDF5 file '" + name + "': " + what + (reason.empty() ? "" : ": " + reason));
}

File File::create(const std::string& path, MPI_Comm comm, const std::string& shown) {
  silence_hdf5_errors();
  File f;
  f.path_ = path;
  f.shown_ = shown.empty() ? path : shown;
  QuietErrors quiet;
  Handle access(H5Pcreate(H5P_FILE_ACCESS));
  int ranks = 1;
  if (comm != MPI_COMM_NULL) MPI_Comm_size(comm, &ranks);
  if (ranks == 1) {
    // In memory, grown 1 MiB at a time, never written by HDF5 (close() writes the image).
    if (H5Pset_fapl_core(access, 1 << 20, 0) < 0) f.fail("cannot set up an in-memory file");
    f.image_ = std::make_unique<Image>();
    H5FD_file_image_callbacks_t callbacks{image_malloc, image_memcpy,     image_realloc,   image_free,
                                          image_udata_copy, image_udata_free, f.image_.get()};
    if (H5Pset_file_image_callbacks(access, &callbacks) < 0) f.fail("cannot set up an in-memory file");
    f.in_memory_ = true;
  } else {
#ifdef H5_HAVE_PARALLEL
    if (H5Pset_fapl_mpio(access, comm, MPI_INFO_NULL) < 0) f.fail("cannot set up MPI-IO access");
    f.transfer_ = Handle(H5Pcreate(H5P_DATASET_XFER));
    if (H5Pset_dxpl_mpio(f.transfer_, H5FD_MPIO_COLLECTIVE) < 0) f.fail("cannot set up collective transfers");
    f.parallel_ = true;
    f.comm_ = comm;
#else
    f.fail("this HDF5 library has no MPI-IO; install libhdf5-openmpi-dev for parallel output");
#endif
  }
  errno = 0;
  f.file_ = Handle(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, access));
  int created = f.file_.get() >= 0 ? 1 : 0;
  if (f.parallel_) MPI_Allreduce(MPI_IN_PLACE, &created, 1, MPI_INT, MPI_MIN, comm);
  if (!created) {
    f.failed_ = true;
    const int err = errno;
    std::string reason = hdf5_reason();
    if (reason.empty() && err != 0) reason = os_reason(err);
    throw WriteError("cannot create '" + f.shown_ + "'" + (f.shown_ != path ? " (as '" + path + "')" : "") + ": " +
                     (reason.empty() ? "directory missing or not writable?" : reason));
  }
  return f;
}

File File::open_read(const std::string& path) {
  silence_hdf5_errors();
  File f;
  f.path_ = path;
  QuietErrors quiet;
  if (H5Fis_hdf5(path.c_str()) <= 0) {
    FILE* probe = std::fopen(path.c_str(), "rb");
    if (!probe) f.fail("no such file (or not readable)");
    std::fclose(probe);
    f.fail("not a readable HDF5 file (truncated or corrupt)");
  }
  f.file_ = Handle(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
  if (f.file_.get() < 0) f.fail("cannot open: not a readable HDF5 file (truncated or corrupt)");
  return f;
}

void File::close() {
  if (file_.get() < 0) return;
  check(H5Fflush(file_, H5F_SCOPE_GLOBAL) >= 0, "flush failed");
  transfer_ = Handle();
  if (in_memory_) {
    // The whole file is the driver's buffer once flushed: written from there (HDF5 never meets
    // the disk), then the file is closed in memory, which frees the buffer.
    const ssize_t size = H5Fget_file_image(file_, nullptr, 0);
    if (size < 0 || !image_ || (size > 0 && (!image_->data || image_->size < static_cast<std::size_t>(size))))
      fail("cannot take the file image");
    try {
      write_whole_file(path_, image_->data, static_cast<std::size_t>(size), shown_);
    } catch (...) {
      H5Fclose(file_.release());
      throw;
    }
    if (H5Fclose(file_.release()) < 0) fail("close failed");
    return;
  }
  // Closing writes the last metadata: its failure is a failed write.
  const bool closed = H5Fclose(file_.release()) >= 0;
  check(closed, "close failed");
}

Handle File::create_group(const std::string& name) const {
  Handle g(H5Gcreate2(file_, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
  check(g.get() >= 0, "cannot create group /" + name);
  return g;
}

Handle File::open_group(const std::string& name) const {
  QuietErrors quiet;
  Handle g(H5Gopen2(file_, name.c_str(), H5P_DEFAULT));
  if (g.get() < 0) fail("group /" + name + " is missing (not a complete polydem file)");
  return g;
}

bool File::has(const std::string& name) const {
  QuietErrors quiet;
  return H5Lexists(file_, name.c_str(), H5P_DEFAULT) > 0;
}

namespace {

void write_attribute_raw(const File& f, hid_t object, const std::string& name, hid_t type, hid_t space,
                         const void* data) {
  Handle a(H5Acreate2(object, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT));
  f.check(a.get() >= 0 && H5Awrite(a, type, data) >= 0, "cannot write attribute '" + name + "'");
}

Handle open_attribute(const File& f, hid_t object, const std::string& name) {
  QuietErrors quiet;
  if (H5Aexists(object, name.c_str()) <= 0) f.fail("attribute '" + name + "' is missing");
  Handle a(H5Aopen(object, name.c_str(), H5P_DEFAULT));
  if (a.get() < 0) f.fail("cannot open attribute '" + name + "'");
  return a;
}

hsize_t attribute_elements(const Handle& a) {
  Handle space(H5Aget_space(a));
  const hssize_t n = H5Sget_simple_extent_npoints(space);
  return n < 0 ? 0 : static_cast<hsize_t>(n);
}

template <class T>
void read_attribute_raw(const File& f, hid_t object, const std::string& name, hid_t type, T* out,
                        hsize_t elements) {
  Handle a = open_attribute(f, object, name);
  if (attribute_elements(a) != elements)
    f.fail("attribute '" + name + "' has " + std::to_string(attribute_elements(a)) + " values, expected " +
           std::to_string(elements));
  QuietErrors quiet;
  if (H5Aread(a, type, out) < 0) f.fail("cannot read attribute '" + name + "'");
}

void write_rows_raw(const File& f, hid_t group, const std::string& name, const RowBlock& block, int columns,
                    hid_t type, const void* data) {
  const int rank = columns == 1 ? 1 : 2;
  const hsize_t dims[2] = {static_cast<hsize_t>(block.total), static_cast<hsize_t>(columns)};
  Handle file_space(H5Screate_simple(rank, dims, nullptr));
  Handle d(H5Dcreate2(group, name.c_str(), type, file_space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
  f.check(d.get() >= 0, "cannot create dataset '" + name + "'");
  if (block.total == 0) return;  // every rank agrees: nothing to transfer
  const hsize_t start[2] = {static_cast<hsize_t>(block.offset), 0};
  const hsize_t count[2] = {static_cast<hsize_t>(block.count), static_cast<hsize_t>(columns)};
  const hsize_t one = 1;
  // A rank without rows still joins the collective write, with empty selections.
  Handle memory_space(block.count > 0 ? H5Screate_simple(rank, count, nullptr) : H5Screate_simple(1, &one, nullptr));
  const double dummy = 0.0;
  if (block.count > 0) {
    H5Sselect_hyperslab(file_space, H5S_SELECT_SET, start, nullptr, count, nullptr);
  } else {
    H5Sselect_none(file_space);
    H5Sselect_none(memory_space);
    data = &dummy;
  }
  f.check(H5Dwrite(d, type, memory_space, file_space, f.transfer(), data) >= 0,
          "cannot write dataset '" + name + "'");
}

}  // namespace

RowSink::RowSink(const File& f, hid_t group, const std::string& name, std::int64_t total, int columns, hid_t type)
    : file_(&f), name_(name), total_(total), columns_(columns), type_(type) {
  if (f.parallel()) throw std::logic_error("RowSink: serial files only");
  const hsize_t dims[2] = {static_cast<hsize_t>(total), static_cast<hsize_t>(columns)};
  Handle space(H5Screate_simple(columns == 1 ? 1 : 2, dims, nullptr));
  dataset_ = Handle(H5Dcreate2(group, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
  f.check(dataset_.get() >= 0, "cannot create dataset '" + name + "'");
}

void RowSink::write(std::int64_t offset, std::int64_t count, const void* data) {
  if (count <= 0) return;
  if (offset < 0 || offset + count > total_) throw std::logic_error("RowSink: rows outside dataset '" + name_ + "'");
  const int rank = columns_ == 1 ? 1 : 2;
  const hsize_t dims[2] = {static_cast<hsize_t>(total_), static_cast<hsize_t>(columns_)};
  const hsize_t start[2] = {static_cast<hsize_t>(offset), 0};
  const hsize_t rows[2] = {static_cast<hsize_t>(count), static_cast<hsize_t>(columns_)};
  Handle file_space(H5Screate_simple(rank, dims, nullptr));
  Handle memory_space(H5Screate_simple(rank, rows, nullptr));
  H5Sselect_hyperslab(file_space, H5S_SELECT_SET, start, nullptr, rows, nullptr);
  file_->check(H5Dwrite(dataset_, type_, memory_space, file_space, H5P_DEFAULT, data) >= 0,
               "cannot write dataset '" + name_ + "'");
}

namespace {

Handle open_dataset(const File& f, hid_t group, const std::string& name, int columns, hsize_t& rows) {
  QuietErrors quiet;
  if (H5Lexists(group, name.c_str(), H5P_DEFAULT) <= 0) f.fail("dataset '" + name + "' is missing");
  Handle d(H5Dopen2(group, name.c_str(), H5P_DEFAULT));
  if (d.get() < 0) f.fail("cannot open dataset '" + name + "'");
  Handle space(H5Dget_space(d));
  const int rank = H5Sget_simple_extent_ndims(space);
  hsize_t dims[2] = {0, 0};
  if (rank < 1 || rank > 2) f.fail("dataset '" + name + "' has an unexpected shape");
  H5Sget_simple_extent_dims(space, dims, nullptr);
  const hsize_t cols = rank == 1 ? 1 : dims[1];
  if ((columns == 1) != (rank == 1) || cols != static_cast<hsize_t>(columns))
    f.fail("dataset '" + name + "' has " + std::to_string(cols) + " columns, expected " + std::to_string(columns));
  rows = dims[0];
  return d;
}

template <class T>
std::vector<T> read_numbers(const File& f, hid_t group, const std::string& name, int columns, hid_t type) {
  hsize_t rows = 0;
  Handle d = open_dataset(f, group, name, columns, rows);
  std::vector<T> out(rows * static_cast<hsize_t>(columns));
  if (out.empty()) return out;
  QuietErrors quiet;
  if (H5Dread(d, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) < 0)
    f.fail("cannot read dataset '" + name + "' (truncated or corrupt)");
  return out;
}

Handle string_type(std::size_t length) {
  Handle t(H5Tcopy(H5T_C_S1));
  H5Tset_size(t, length > 0 ? length : 1);
  H5Tset_strpad(t, H5T_STR_NULLPAD);
  return t;
}

}  // namespace

void write_attribute(const File& f, hid_t object, const std::string& name, double value) {
  Handle space(H5Screate(H5S_SCALAR));
  write_attribute_raw(f, object, name, H5T_NATIVE_DOUBLE, space, &value);
}
void write_attribute(const File& f, hid_t object, const std::string& name, std::int64_t value) {
  Handle space(H5Screate(H5S_SCALAR));
  write_attribute_raw(f, object, name, H5T_NATIVE_INT64, space, &value);
}
void write_attribute(const File& f, hid_t object, const std::string& name, const std::array<double, 3>& value) {
  const hsize_t three = 3;
  Handle space(H5Screate_simple(1, &three, nullptr));
  write_attribute_raw(f, object, name, H5T_NATIVE_DOUBLE, space, value.data());
}
void write_attribute(const File& f, hid_t object, const std::string& name, const std::string& value) {
  Handle space(H5Screate(H5S_SCALAR));
  Handle type = string_type(value.size());
  const std::string padded = value.empty() ? std::string(1, '\0') : value;
  write_attribute_raw(f, object, name, type, space, padded.data());
}

double read_double_attribute(const File& f, hid_t object, const std::string& name) {
  double v = 0.0;
  read_attribute_raw(f, object, name, H5T_NATIVE_DOUBLE, &v, 1);
  return v;
}
std::int64_t read_int_attribute(const File& f, hid_t object, const std::string& name) {
  std::int64_t v = 0;
  read_attribute_raw(f, object, name, H5T_NATIVE_INT64, &v, 1);
  return v;
}
std::array<double, 3> read_vec3_attribute(const File& f, hid_t object, const std::string& name) {
  std::array<double, 3> v{{0.0, 0.0, 0.0}};
  read_attribute_raw(f, object, name, H5T_NATIVE_DOUBLE, v.data(), 3);
  return v;
}
std::string read_string_attribute(const File& f, hid_t object, const std::string& name) {
  Handle a = open_attribute(f, object, name);
  Handle type(H5Aget_type(a));
  if (H5Tget_class(type) != H5T_STRING || H5Tis_variable_str(type) > 0)
    f.fail("attribute '" + name + "' is not a fixed-length string");
  const std::size_t size = H5Tget_size(type);
  std::string buffer(size, '\0');
  Handle memory = string_type(size);
  QuietErrors quiet;
  if (H5Aread(a, memory, buffer.data()) < 0) f.fail("cannot read attribute '" + name + "'");
  return buffer.substr(0, buffer.find('\0'));
}

RowBlock row_block(std::int64_t local_rows, MPI_Comm comm) {
  RowBlock b;
  b.count = local_rows;
  long long mine = local_rows, before = 0, total = 0;
  MPI_Exscan(&mine, &before, 1, MPI_LONG_LONG, MPI_SUM, comm);
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  b.offset = rank == 0 ? 0 : before;  // MPI_Exscan leaves rank 0's result undefined
  MPI_Allreduce(&mine, &total, 1, MPI_LONG_LONG, MPI_SUM, comm);
  b.total = total;
  return b;
}

void write_rows(const File& f, hid_t group, const std::string& name, const RowBlock& block, int columns,
                const double* data) {
  write_rows_raw(f, group, name, block, columns, H5T_NATIVE_DOUBLE, data);
}
void write_rows(const File& f, hid_t group, const std::string& name, const RowBlock& block, int columns,
                const std::int64_t* data) {
  write_rows_raw(f, group, name, block, columns, H5T_NATIVE_INT64, data);
}
void write_rows(const File& f, hid_t group, const std::string& name, const RowBlock& block, int columns,
                const std::int32_t* data) {
  write_rows_raw(f, group, name, block, columns, H5T_NATIVE_INT32, data);
}

void write_strings(const File& f, hid_t group, const std::string& name, const std::vector<std::string>& values) {
  Handle type(H5Tcopy(H5T_C_S1));
  H5Tset_size(type, H5T_VARIABLE);
  const hsize_t n = values.size();
  Handle space(H5Screate_simple(1, &n, nullptr));
  Handle d(H5Dcreate2(group, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
  if (d.get() < 0) f.fail("cannot create dataset '" + name + "'");
  if (values.empty()) return;
  std::vector<const char*> pointers;
  for (const auto& v : values) pointers.push_back(v.c_str());
  if (H5Dwrite(d, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, pointers.data()) < 0)
    f.fail("cannot write dataset '" + name + "'");
}

std::vector<double> read_doubles(const File& f, hid_t group, const std::string& name, int columns) {
  return read_numbers<double>(f, group, name, columns, H5T_NATIVE_DOUBLE);
}
std::vector<std::int64_t> read_int64s(const File& f, hid_t group, const std::string& name, int columns) {
  return read_numbers<std::int64_t>(f, group, name, columns, H5T_NATIVE_INT64);
}
std::vector<int> read_ints(const File& f, hid_t group, const std::string& name, int columns) {
  return read_numbers<int>(f, group, name, columns, H5T_NATIVE_INT);
}

std::vector<std::string> read_strings(const File& f, hid_t group, const std::string& name) {
  hsize_t rows = 0;
  Handle d = open_dataset(f, group, name, 1, rows);
  std::vector<std::string> out;
  if (rows == 0) return out;
  Handle type(H5Tcopy(H5T_C_S1));
  H5Tset_size(type, H5T_VARIABLE);
  std::vector<char*> pointers(rows, nullptr);
  QuietErrors quiet;
  if (H5Dread(d, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, pointers.data()) < 0)
    f.fail("cannot read dataset '" + name + "' (truncated or corrupt)");
  for (char* p : pointers) out.emplace_back(p ? p : "");
  Handle space(H5Dget_space(d));
  H5Dvlen_reclaim(type, space, H5P_DEFAULT, pointers.data());
  return out;
}

std::string temporary_name(const std::string& path, MPI_Comm comm) {
  long long pid = static_cast<long long>(::getpid());
  if (comm != MPI_COMM_NULL) MPI_Bcast(&pid, 1, MPI_LONG_LONG, 0, comm);
  return path + ".tmp." + std::to_string(pid);
}

namespace {
void fsync_path(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0) return;
  ::fsync(fd);
  ::close(fd);
}
}  // namespace

void publish(const std::string& temporary, const std::string& path, MPI_Comm comm) {
  int rank = 0;
  if (comm != MPI_COMM_NULL) {
    MPI_Barrier(comm);  // every rank has closed its part of the file
    MPI_Comm_rank(comm, &rank);
  }
  int ok = 1, err = 0;
  if (rank == 0) {
    fsync_path(temporary);
    ok = std::rename(temporary.c_str(), path.c_str()) == 0;
    if (!ok) err = errno;
    if (ok) {
      const std::filesystem::path parent = std::filesystem::path(path).parent_path();
      fsync_path(parent.empty() ? std::string(".") : parent.string());  // the rename itself
    }
  }
  if (comm != MPI_COMM_NULL) MPI_Bcast(&ok, 1, MPI_INT, 0, comm);
  if (comm != MPI_COMM_NULL) MPI_Bcast(&err, 1, MPI_INT, 0, comm);
  if (!ok) throw WriteError("cannot rename '" + temporary + "' to '" + path + "': " + os_reason(err));
}

std::int64_t dataset_rows(const File& f, hid_t group, const std::string& name) {
  QuietErrors quiet;
  Handle d(H5Dopen2(group, name.c_str(), H5P_DEFAULT));
  if (d.get() < 0) f.fail("dataset '" + name + "' is missing");
  Handle space(H5Dget_space(d));
  hsize_t dims[2] = {0, 0};
  if (H5Sget_simple_extent_ndims(space) < 1) f.fail("dataset '" + name + "' has an unexpected shape");
  H5Sget_simple_extent_dims(space, dims, nullptr);
  return static_cast<std::int64_t>(dims[0]);
}

}  // namespace polydem::app::h5

namespace polydem::app {
bool parallel_hdf5_file_left_open() { return h5::parallel_file_abandoned; }
}  // namespace polydem::app
