#include "io/hdf5_io.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <stdexcept>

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

void File::fail(const std::string& what) const { throw std::runtime_error("HDF5 file '" + path_ + "': " + what); }

File File::create(const std::string& path, MPI_Comm comm) {
  File f;
  f.path_ = path;
  QuietErrors quiet;
  Handle access(H5Pcreate(H5P_FILE_ACCESS));
  if (comm != MPI_COMM_NULL) {
#ifdef H5_HAVE_PARALLEL
    if (H5Pset_fapl_mpio(access, comm, MPI_INFO_NULL) < 0) f.fail("cannot set up MPI-IO access");
    f.transfer_ = Handle(H5Pcreate(H5P_DATASET_XFER));
    if (H5Pset_dxpl_mpio(f.transfer_, H5FD_MPIO_COLLECTIVE) < 0) f.fail("cannot set up collective transfers");
    f.parallel_ = true;
#else
    int ranks = 1;
    MPI_Comm_size(comm, &ranks);
    if (ranks > 1) f.fail("this HDF5 library has no MPI-IO; install libhdf5-openmpi-dev for parallel output");
#endif
  }
  f.file_ = Handle(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, access));
  if (f.file_.get() < 0) f.fail("cannot create the file (directory missing or not writable?)");
  return f;
}

File File::open_read(const std::string& path) {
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
  if (H5Fflush(file_, H5F_SCOPE_GLOBAL) < 0) fail("flush failed");
  transfer_ = Handle();
  // Closing writes the last metadata: its failure is a failed write.
  if (H5Fclose(file_.release()) < 0) fail("close failed");
}

Handle File::create_group(const std::string& name) const {
  Handle g(H5Gcreate2(file_, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
  if (g.get() < 0) fail("cannot create group /" + name);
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
  if (a.get() < 0 || H5Awrite(a, type, data) < 0) f.fail("cannot write attribute '" + name + "'");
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
  if (d.get() < 0) f.fail("cannot create dataset '" + name + "'");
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
  if (H5Dwrite(d, type, memory_space, file_space, f.transfer(), data) < 0)
    f.fail("cannot write dataset '" + name + "'");
}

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
  int ok = 1;
  if (rank == 0) {
    fsync_path(temporary);
    ok = std::rename(temporary.c_str(), path.c_str()) == 0;
    if (ok) {
      const std::filesystem::path parent = std::filesystem::path(path).parent_path();
      fsync_path(parent.empty() ? std::string(".") : parent.string());  // the rename itself
    }
  }
  if (comm != MPI_COMM_NULL) MPI_Bcast(&ok, 1, MPI_INT, 0, comm);
  if (!ok) throw std::runtime_error("cannot rename '" + temporary + "' to '" + path + "'");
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
