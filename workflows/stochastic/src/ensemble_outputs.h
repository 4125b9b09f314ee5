#pragma once
// Internal to periscale_stochastic: what the gather writes of one case at one impact speed (its
// row of table.csv, its group of ensemble.h5, its entry in summary.json) and the field
// differences between cases, from the loaded realizations and their statistics.
#include "periscale/core/hdf5_io.h"
#include "periscale/core/xdmf.h"
#include "periscale/workflows/csv.h"
#include "periscale/workflows/study.h"

#include "case_statistics.h"
#include "realization_file.h"

#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace periscale::workflows::detail {

// Wilson 95 % interval of a binomial proportion k/n.
std::pair<double, double> wilson(std::size_t k, std::size_t n);

// the case's row of table.csv
void add_case_row(CsvTable& table, const StudyCase& sc, double speed, const CaseStats& st,
                  const CaseColumns& col);

// The case's group g of ensemble.h5: every realization's values (realization_index order),
// the tracer histories and their element-wise statistics hs, the mid-plane fields, the naive
// run. Returns the mid-plane XDMF time series when every realization has the same fields.
std::optional<std::vector<xdmf::Grid>>
write_case_group(h5::File& ens, const std::string& g, const StudyCase& sc,
                 const std::vector<Loaded>& rs, const std::vector<double>& indices,
                 const CaseColumns& col, const CaseStats& st, const Loaded& naive,
                 const std::vector<randomfields::EnsembleSummary>& hs);

// the case's entry in summary.json
std::string case_json(const StudyCase& sc, double speed, const CaseStats& st,
                      const CaseColumns& col, const std::vector<Loaded>& rs);

// Every node's final speed, case against case at each speed (first realization of each):
// field_differences.csv and the summary's entries.
struct FieldDifferences {
  std::string csv;
  std::vector<std::string> json_items;
};
FieldDifferences
field_differences(const std::vector<StudyCase>& cases, const std::vector<double>& speeds,
                  const std::map<std::pair<std::size_t, std::size_t>, Loaded>& first);

} // namespace periscale::workflows::detail
