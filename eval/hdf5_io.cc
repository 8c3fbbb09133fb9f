#include "eval/hdf5_io.h"

#include <algorithm>
#include <filesystem>
#include <stdexcept>

#include <hdf5.h>

#include "graph/atomic_file.h"

namespace flowclas::eval {

namespace {

// Closes an HDF5 handle on scope exit.
class Handle {
 public:
  Handle(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  ~Handle() {
    if (id_ >= 0) close_(id_);
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  hid_t get() const { return id_; }

 private:
  hid_t id_;
  herr_t (*close_)(hid_t);
};

[[noreturn]] void Fail(const std::string& path, const std::string& what) {
  throw std::runtime_error(path + ": " + what);
}

void WriteTo(const std::string& tmp, const std::string& path, const cv::Mat& half,
             const Hdf5WriteOptions& options) {
  Handle file(H5Fcreate(tmp.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose);
  if (file.get() < 0) Fail(path, "cannot create the HDF5 file " + tmp);
  Handle type(H5Tcopy(H5T_IEEE_F32LE), H5Tclose);
  // Sign bit 15, exponent bits 10..14, mantissa bits 0..9; the precision must shrink to 16 bits
  // before the size can.
  if (type.get() < 0) Fail(path, "cannot copy the HDF5 float32 type");
  if (H5Tset_fields(type.get(), 15, 10, 5, 0, 10) < 0) Fail(path, "H5Tset_fields failed");
  if (H5Tset_precision(type.get(), 16) < 0) Fail(path, "H5Tset_precision failed");
  if (H5Tset_size(type.get(), 2) < 0) Fail(path, "H5Tset_size failed");
  if (H5Tset_ebias(type.get(), 15) < 0) Fail(path, "H5Tset_ebias failed");
  const hsize_t dims[2] = {static_cast<hsize_t>(half.rows), static_cast<hsize_t>(half.cols)};
  Handle space(H5Screate_simple(2, dims, nullptr), H5Sclose);
  Handle props(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
  const hsize_t rows_per_chunk =
      std::clamp<hsize_t>((1u << 19) / std::max<hsize_t>(1, dims[1]), 1, dims[0]);
  const hsize_t chunk[2] = {rows_per_chunk, dims[1]};
  // No object timestamps: the same scores give the same bytes, whenever they are written.
  if (space.get() < 0 || props.get() < 0 || H5Pset_chunk(props.get(), 2, chunk) < 0 ||
      H5Pset_deflate(props.get(), static_cast<unsigned>(options.gzip_level)) < 0 ||
      H5Pset_obj_track_times(props.get(), 0) < 0) {
    Fail(path, "cannot set up the HDF5 dataset layout");
  }
  Handle dataset(H5Dcreate2(file.get(), options.dataset.c_str(), type.get(), space.get(),
                            H5P_DEFAULT, props.get(), H5P_DEFAULT),
                 H5Dclose);
  if (dataset.get() < 0) Fail(path, "cannot create dataset '" + options.dataset + "'");
  if (H5Dwrite(dataset.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, half.ptr()) < 0) {
    Fail(path, "writing dataset '" + options.dataset + "' failed");
  }
}

}  // namespace

void WriteHdf5Float16(const std::string& path, const cv::Mat& map,
                      const Hdf5WriteOptions& options) {
  if (map.type() != CV_32FC1 || map.empty()) Fail(path, "WriteHdf5Float16 needs a CV_32FC1 map");
  if (options.gzip_level < 0 || options.gzip_level > 9) Fail(path, "gzip level must be 0..9");
  cv::Mat half;
  map.convertTo(half, CV_16F);
  if (!half.isContinuous()) half = half.clone();
  const std::string tmp = TempPathFor(path);
  try {
    WriteTo(tmp, path, half, options);
  } catch (...) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    throw;
  }
  CommitTempFile(tmp, path);
}

}  // namespace flowclas::eval
