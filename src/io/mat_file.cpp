// MATLAB MAT files of a trial's time series through libmatio (io/output.hpp, docs/LIBRARY.md).
#include <matio.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <memory>
#include <set>

#include "rehab/core/error.hpp"
#include "rehab/io/output.hpp"

namespace fs = std::filesystem;

namespace rehab::io {
namespace {

struct MatCloser {
  void operator()(mat_t* m) const { Mat_Close(m); }
};
struct VarFreer {
  void operator()(matvar_t* v) const { Mat_VarFree(v); }
};
using MatVarPtr = std::unique_ptr<matvar_t, VarFreer>;

/// A 1 x n char array (MATLAB text); matio copies `text`.
MatVarPtr char_var(const std::string& text) {
  size_t dims[2] = {1, text.size()};
  return MatVarPtr(
      Mat_VarCreate(nullptr, MAT_C_CHAR, MAT_T_UTF8, 2, dims, const_cast<char*>(text.data()), 0));
}

bool is_identifier_char(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_';
}

}  // namespace

std::vector<std::string> mat_variable_names(const core::TrialLog& log) {
  std::set<std::string> taken = {"units", "columns"};
  std::vector<std::string> names;
  for (int c = 0; c < log.cols(); ++c) {
    std::string n = log.name(c);
    for (char& ch : n)
      if (!is_identifier_char(ch)) ch = '_';
    if (n.empty() || !((n[0] >= 'a' && n[0] <= 'z') || (n[0] >= 'A' && n[0] <= 'Z'))) n = "x" + n;
    if (n.size() > 63) n.resize(63);  // MATLAB's namelengthmax
    std::string unique = n;
    for (int k = 2; taken.count(unique); ++k) {
      const std::string suffix = "_" + std::to_string(k);
      unique = n.substr(0, 63 - suffix.size()) + suffix;
    }
    taken.insert(unique);
    names.push_back(unique);
  }
  return names;
}

void write_mat(const core::TrialLog& log, const std::string& path) {
  const std::string tmp = path + ".tmp";
  const auto names = mat_variable_names(log);
  auto fail = [&](const std::string& what) {
    std::error_code ec;
    fs::remove(tmp, ec);
    return RunFailure("cannot write " + tmp + ": " + what);
  };
  {
    std::unique_ptr<mat_t, MatCloser> mat(
        Mat_CreateVer(tmp.c_str(), "rehab time series (MATLAB 5.0 MAT-file)", MAT_FT_MAT5));
    if (!mat) throw fail(std::strerror(errno));
    size_t dims[2] = {log.rows(), 1};
    for (int c = 0; c < log.cols(); ++c) {
      std::vector<double> column = log.column(c);
      MatVarPtr v(
          Mat_VarCreate(names[c].c_str(), MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims, column.data(), 0));
      if (!v || Mat_VarWrite(mat.get(), v.get(), MAT_COMPRESSION_ZLIB) != 0)
        throw fail("column '" + log.name(c) + "' (disk full?)");
    }
    // units.<variable> = 'unit'
    std::vector<const char*> fields;
    for (const auto& n : names) fields.push_back(n.c_str());
    fields.push_back(nullptr);
    const size_t one[2] = {1, 1};
    MatVarPtr units(Mat_VarCreateStruct2("units", 2, one, fields.data()));
    if (!units) throw fail("the units struct");
    for (int c = 0; c < log.cols(); ++c)
      // The struct owns the field from here on.
      Mat_VarSetStructFieldByName(units.get(), names[c].c_str(), 0,
                                  char_var(log.unit(c)).release());
    if (Mat_VarWrite(mat.get(), units.get(), MAT_COMPRESSION_ZLIB) != 0)
      throw fail("the units struct (disk full?)");
    // columns = {'t [s]', ...}: the CSV's header cells, in column order.
    size_t cell_dims[2] = {1, static_cast<size_t>(log.cols())};
    MatVarPtr columns(Mat_VarCreate("columns", MAT_C_CELL, MAT_T_CELL, 2, cell_dims, nullptr, 0));
    if (!columns) throw fail("the columns cell");
    for (int c = 0; c < log.cols(); ++c)
      Mat_VarSetCell(columns.get(), c, char_var(log.name(c) + " [" + log.unit(c) + "]").release());
    if (Mat_VarWrite(mat.get(), columns.get(), MAT_COMPRESSION_ZLIB) != 0)
      throw fail("the columns cell (disk full?)");
  }
  move_into_place(tmp, path);
}

}  // namespace rehab::io
