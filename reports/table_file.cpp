#include "reports/table_file.hpp"

#include <stdexcept>

#include <hdf5.h>

namespace lamiflow::reports {
namespace {

void check(herr_t rc, const std::string& what) {
  if (rc < 0) throw std::runtime_error("HDF5: " + what);
}

void string_attribute(hid_t obj, const std::string& name, const std::string& value) {
  const hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, value.empty() ? 1 : value.size());
  H5Tset_cset(type, H5T_CSET_UTF8);
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t a = H5Acreate2(obj, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT);
  const std::string v = value.empty() ? std::string(1, '\0') : value;
  check(H5Awrite(a, type, v.data()), "attribute " + name);
  H5Aclose(a);
  H5Sclose(space);
  H5Tclose(type);
}

}  // namespace

void write_table_h5(const std::string& path, const std::vector<TableColumn>& columns,
                    const std::map<std::string, std::string>& attributes) {
  const hid_t f = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (f < 0) throw std::runtime_error("HDF5: cannot create " + path);
  const hid_t g = H5Gcreate2(f, "summary", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  std::string order;
  for (const TableColumn& c : columns) {
    order += (order.empty() ? "" : ",") + c.name;
    const hsize_t n = c.text.empty() ? c.numbers.size() : c.text.size();
    const hid_t space = H5Screate_simple(1, &n, nullptr);
    hid_t d = -1;
    if (c.text.empty()) {
      d = H5Dcreate2(g, c.name.c_str(), H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
      if (d < 0) throw std::runtime_error("HDF5: cannot create column " + c.name);
      if (n > 0) check(H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, c.numbers.data()), "column " + c.name);
    } else {
      const hid_t type = H5Tcopy(H5T_C_S1);
      H5Tset_size(type, H5T_VARIABLE);
      H5Tset_cset(type, H5T_CSET_UTF8);
      d = H5Dcreate2(g, c.name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
      if (d < 0) throw std::runtime_error("HDF5: cannot create column " + c.name);
      std::vector<const char*> ptr;
      for (const auto& s : c.text) ptr.push_back(s.c_str());
      if (n > 0) check(H5Dwrite(d, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, ptr.data()), "column " + c.name);
      H5Tclose(type);
    }
    if (!c.unit.empty()) string_attribute(d, "unit", c.unit);
    if (!c.doc.empty()) string_attribute(d, "doc", c.doc);
    H5Dclose(d);
    H5Sclose(space);
  }
  string_attribute(g, "columns", order);
  for (const auto& [k, v] : attributes) string_attribute(f, k, v);
  H5Gclose(g);
  H5Fclose(f);
}

std::vector<double> read_table_column(const std::string& path, const std::string& name) {
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f < 0) throw std::runtime_error("HDF5: cannot open " + path);
  const hid_t d = H5Dopen2(f, ("summary/" + name).c_str(), H5P_DEFAULT);
  if (d < 0) {
    H5Fclose(f);
    throw std::runtime_error("HDF5: " + path + " has no column " + name);
  }
  const hid_t space = H5Dget_space(d);
  hsize_t n = 0;
  H5Sget_simple_extent_dims(space, &n, nullptr);
  std::vector<double> v(n);
  if (n > 0) check(H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), "read " + name);
  H5Sclose(space);
  H5Dclose(d);
  H5Fclose(f);
  return v;
}

}  // namespace lamiflow::reports
