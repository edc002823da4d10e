// --format mat (io/output.hpp, docs/LIBRARY.md): a MAT file read back with libmatio holds every
// column of the CSV of the same log with the same values, under the documented MATLAB names,
// with the units and the original headers; the CLI writes one per command and refuses a bad
// --format with exit 2 and nothing written.
#include <matio.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

#include "../test_util.hpp"
#include "rehab/core/trial_log.hpp"
#include "rehab/io/output.hpp"

namespace fs = std::filesystem;
using rehab::test::TempDir;

namespace {

struct Csv {
  std::vector<std::string> header;
  std::vector<std::vector<double>> columns;
};

Csv read_csv(const std::string& path) {
  Csv csv;
  std::ifstream in(path);
  std::string line;
  EXPECT_TRUE(std::getline(in, line)) << path;
  std::stringstream h(line);
  for (std::string cell; std::getline(h, cell, ',');) csv.header.push_back(cell);
  csv.columns.resize(csv.header.size());
  while (std::getline(in, line)) {
    std::stringstream r(line);
    size_t c = 0;
    for (std::string cell; std::getline(r, cell, ','); ++c) {
      EXPECT_LT(c, csv.columns.size()) << line;
      // strtod, not stod: a subnormal value (a velocity decaying to 1e-320) is a number here.
      char* end = nullptr;
      const double v = std::strtod(cell.c_str(), &end);
      EXPECT_TRUE(!cell.empty() && *end == '\0') << "not a number: " << cell;
      if (c < csv.columns.size()) csv.columns[c].push_back(v);
    }
    EXPECT_EQ(c, csv.columns.size()) << line;
  }
  return csv;
}

struct MatFile {
  struct Close {
    void operator()(mat_t* m) const { Mat_Close(m); }
  };
  struct Free {
    void operator()(matvar_t* v) const { Mat_VarFree(v); }
  };
  std::unique_ptr<mat_t, Close> mat;
  explicit MatFile(const std::string& path) : mat(Mat_Open(path.c_str(), MAT_ACC_RDONLY)) {}
  std::unique_ptr<matvar_t, Free> read(const std::string& name) const {
    return std::unique_ptr<matvar_t, Free>(Mat_VarRead(mat.get(), name.c_str()));
  }
};

std::string text_of(const matvar_t* v) {
  if (!v || v->class_type != MAT_C_CHAR) return "<not text>";
  const size_t n = v->nbytes;
  return n ? std::string(static_cast<const char*>(v->data), n) : std::string();
}

/// Every column of `csv_path` is in `mat_path` under its MATLAB name with the same values (to
/// the CSV's 10 significant digits), its unit in `units` and its header cell in `columns`.
void expect_same_columns(const std::string& csv_path, const std::string& mat_path,
                         const std::vector<std::string>& var_names) {
  const Csv csv = read_csv(csv_path);
  ASSERT_EQ(csv.header.size(), var_names.size());
  const MatFile m(mat_path);
  ASSERT_TRUE(m.mat) << mat_path;
  const auto units = m.read("units");
  ASSERT_TRUE(units);
  ASSERT_EQ(units->class_type, MAT_C_STRUCT);
  const auto columns = m.read("columns");
  ASSERT_TRUE(columns);
  ASSERT_EQ(columns->class_type, MAT_C_CELL);
  ASSERT_EQ(columns->dims[1], csv.header.size());
  for (size_t c = 0; c < csv.header.size(); ++c) {
    SCOPED_TRACE(csv.header[c] + " as " + var_names[c]);
    const auto v = m.read(var_names[c]);
    ASSERT_TRUE(v);
    ASSERT_EQ(v->class_type, MAT_C_DOUBLE);
    ASSERT_EQ(v->rank, 2);
    ASSERT_EQ(v->dims[0], csv.columns[c].size());
    ASSERT_EQ(v->dims[1], 1u);
    const auto* data = static_cast<const double*>(v->data);
    for (size_t r = 0; r < csv.columns[c].size(); ++r)
      ASSERT_TRUE(rehab::test::near(data[r], csv.columns[c][r], 1e-300, 1e-9)) << "row " << r;
    EXPECT_EQ(text_of(Mat_VarGetCell(columns.get(), static_cast<int>(c))), csv.header[c]);
    const std::string header = csv.header[c];
    const std::string unit = header.substr(header.find(" [") + 2);
    EXPECT_EQ(text_of(Mat_VarGetStructFieldByName(units.get(), var_names[c].c_str(), 0)),
              unit.substr(0, unit.size() - 1));
  }
}

}  // namespace

TEST(MatFile, EveryCsvColumnReadsBackWithTheSameValuesNamesAndUnits) {
  rehab::core::TrialLog log;
  log.add_column("t", "s");
  log.add_column("x des", "m");              // not an identifier: x_des
  log.add_column("9lives", "1");             // starts with a digit: x9lives
  log.add_column("units", "N m");            // the units struct's name: units_2
  log.add_column("x_des", "m/s");            // taken by the first sanitized name: x_des_2
  log.add_column(std::string(80, 'a'), "");  // cut to MATLAB's 63 characters
  for (int r = 0; r < 257; ++r) {
    const size_t row = log.new_row();
    for (int c = 0; c < log.cols(); ++c)
      log.set(row, c, (r - 100) * 0.001 * (c + 1) + (c == 3 ? 1e-7 : 0.0));
  }
  const auto names = rehab::io::mat_variable_names(log);
  ASSERT_EQ(names.size(), 6u);
  EXPECT_EQ(names[0], "t");
  EXPECT_EQ(names[1], "x_des");
  EXPECT_EQ(names[2], "x9lives");
  EXPECT_EQ(names[3], "units_2");
  EXPECT_EQ(names[4], "x_des_2");
  EXPECT_EQ(names[5], std::string(63, 'a'));
  TempDir dir("rehab_mat_");
  rehab::io::write_csv(log, dir.file("trial.csv"));
  rehab::io::write_mat(log, dir.file("trial.mat"));
  EXPECT_FALSE(fs::exists(dir.file("trial.mat.tmp")));
  expect_same_columns(dir.file("trial.csv"), dir.file("trial.mat"), names);
}

TEST(MatFile, ClockTrialAsCsvAndAsMatHoldsTheSameColumns) {
  TempDir dir("rehab_mat_cli_");
  std::string err;
  for (const std::string fmt : {"csv", "mat"})
    ASSERT_EQ(rehab::test::run_cli({"clock", "--device", "cbm-motus", "--seed", "2", "--no-db",
                                    "--format", fmt, "--out", dir.file(fmt)},
                                   nullptr, &err),
              0)
        << err;
  EXPECT_FALSE(fs::exists(dir.file("mat/clock.csv")));
  EXPECT_FALSE(fs::exists(dir.file("csv/clock.mat")));
  // rehab's column names are MATLAB identifiers already: the names are the CSV's.
  const Csv csv = read_csv(dir.file("csv/clock.csv"));
  std::vector<std::string> names;
  for (const auto& h : csv.header) names.push_back(h.substr(0, h.find(" [")));
  expect_same_columns(dir.file("csv/clock.csv"), dir.file("mat/clock.mat"), names);
}

TEST(MatFile, BadFormatIsExitTwoAndWritesNothing) {
  TempDir dir("rehab_mat_bad_");
  std::string err;
  EXPECT_EQ(rehab::test::run_cli({"clock", "--no-db", "--format", "xlsx", "--out", dir.file("out")},
                                 nullptr, &err),
            2);
  EXPECT_NE(err.find("--format"), std::string::npos) << err;
  EXPECT_NE(err.find("expected csv or mat"), std::string::npos) << err;
  EXPECT_EQ(rehab::test::run_cli({"clock", "--no-db", "--format", "mat"}, nullptr, &err), 2);
  EXPECT_NE(err.find("--format: needs --out"), std::string::npos) << err;
  EXPECT_TRUE(fs::is_empty(dir.path));
}
