#pragma once
// Shared conventions of every periscale workflow (the only layer that parses input):
//   <workflow> [file.prm|file.json] [--set section/key=value ...] [--output DIR]
//              [--print-parameters [prm|json]] [--version] [--help]
// Parameters are deal.II ParameterHandler entries with documentation, defaults and patterns.
// Unknown keys, wrong types and out-of-range values stop the run before any work, naming the
// parameter, the file and line (or the --set argument) and the allowed range.
#include <deal.II/base/parameter_handler.h>

#include <chrono>
#include <filesystem>
#include <functional>
#include <map>
#include <set>
#include <string>
#include <vector>

namespace periscale {
const char* git_revision();
}

namespace periscale::workflows {

class App {
public:
  App(std::string name, std::string description);
  ~App();
  App(const App&) = delete;
  App& operator=(const App&) = delete;

  dealii::ParameterHandler prm;
  // Name of the output folder's lock file, from the parsed parameters (default
  // ".periscale.lock"). Jobs that may share a folder by design (a study's realization ranges)
  // take a lock of their own.
  std::function<std::string(dealii::ParameterHandler&)> lock_name;
  // Subfolders that hold results shared between runs by design (a study's realizations/ and
  // naive/, keyed by their physics inputs): left out of the end-of-run check for an earlier
  // run's files.
  std::vector<std::string> shared_subfolders;
  // Parameter files whose lists name the sections that follow (a problem's `body: NAME`):
  // parse reads the input once with the fixed declarations, passes that handler here to
  // declare the named sections in prm, then reads it for good (unknown keys are errors again).
  std::function<void(dealii::ParameterHandler& prm, const dealii::ParameterHandler& listed)>
      declare_named;
  std::string named_sections_help; // printed after --help's listing

  // Declares (callback), reads the input file and --set overrides, creates the output folder
  // and locks it (OUTPUT/.periscale.lock, held until exit; a second run into the same folder
  // stops with the other run's pid).
  // Returns false when --help, --version or --print-parameters was printed: the caller exits 0.
  bool parse(int argc, char** argv, const std::function<void(dealii::ParameterHandler&)>& declare);

  // Where a parameter's value came from: "FILE:LINE", "--set (command line)" or "default".
  std::string origin(const std::string& path) const;
  // The resolved value of a parameter path ("?" when it is not declared).
  std::string value_of(const std::string& path) const;
  // Formats an InvalidParameter (or other error) with the origin of its parameter.
  std::string explain(const std::exception& e) const;

  const std::string& name() const { return name_; }
  const std::filesystem::path& output_dir() const { return output_dir_; }
  std::filesystem::path output(const std::string& file) const { return output_dir_ / file; }
  // Resolved parameters as PRM text (stored in every result file and as parameters.prm).
  std::string resolved_parameters() const;
  std::string input_file() const { return input_file_; }
  // After a successful run (run_workflow calls it; rank 0): writes run_files.txt, the files of
  // this run (written since it started, or read by it), and warns about the others in the
  // folder, which an earlier run left (snapshots of other times, another workflow's tables).
  // Returns those others, relative to the folder.
  std::vector<std::string> record_run_files() const;
  // A file of this run that it did not write or read itself (a snapshot written before the
  // resume it continues), relative to the output folder.
  void adopt(const std::string& file) { adopted_.insert(file); }

private:
  std::string name_, description_, input_file_;
  std::filesystem::path output_dir_;
  std::map<std::string, std::string> origins_;
  struct JsonValue {
    std::string value, parameter, where; // a JSON file's string or array value, for errors
  };
  std::vector<JsonValue> json_values_;
  int lock_fd_ = -1;
  std::filesystem::file_time_type started_{};
  void index_input_file(const std::string& file);
  // Throws, naming `where`, the closest declared name and the section's entries, unless path is
  // a declared entry (or, section_allowed, a section).
  void require_declared(const std::string& path, const std::string& where,
                        bool section_allowed) const;
  mutable std::set<std::string> declared_entries_, declared_sections_;
  std::set<std::string> adopted_;
  std::string normalize_json(const std::string& text, const std::string& file);
  bool input_is_json() const; // the input file ends in .json
  // the input file's text in deal.II's mangled-key form (normalize_json)
  std::string read_normalized_json();
  static std::string demangle_message(const std::string& m);
  void lock_output_folder();
  // The first pass for declare_named (parameter_first_pass.cc): the file and the --set values
  // read leniently into a handler of the fixed declarations.
  void first_pass(const std::function<void(dealii::ParameterHandler&)>& declare,
                  const std::vector<std::pair<std::string, std::string>>& sets);
};

// `--version` text: periscale version, git revision, build type, target ISA, dependency versions.
std::string version_text(const std::string& workflow);
// deal.II's JSON output with its mangled keys ("n_5frealizations") turned into ordinary ones.
std::string plain_json_keys(const std::string& text);

// Runs body() and turns every exception into a clear message on stderr and exit code 1.
int run_workflow(App& app, const std::function<int()>& body);

// Progress of long work: fraction, rate and ETA on a terminal (updated in place); in a batch log
// (no terminal) one line with fraction and ETA per 10 % or per 5 minutes, and start/done lines.
class Progress {
public:
  Progress(std::string stage, std::size_t total);
  void update(std::size_t done);
  void finish();

private:
  std::string stage_;
  std::size_t total_;
  bool tty_;
  int last_decile_ = 0; // batch logs: the last 10 % step reported
  std::chrono::steady_clock::time_point t0_, last_;
};

// Minimal JSON building (numbers: NaN/inf -> null).
std::string json_number(double x);
std::string json_string(const std::string& s);
std::string json_array(const std::vector<std::string>& items);
std::string json_object(const std::vector<std::pair<std::string, std::string>>& members);

// periscale's data folder, share/periscale (reference-values.csv, scripts/): found relative to
// the executable (<bin>/../share/periscale, in the build tree and in an installed tree), else in
// the source tree it was built from; PERISCALE_DATA_DIR overrides. Throws when none has it.
std::filesystem::path data_dir();
// Python for the figure scripts: PERISCALE_PYTHON, default Debian's /usr/bin/python3 (where
// python3-matplotlib and python3-h5py live).
std::string python_interpreter();

// Runs a plotting script of share/periscale/scripts with python_interpreter(). A missing
// plotting stack only warns. Returns true if it ran cleanly.
bool run_plot_script(const std::string& script, const std::vector<std::string>& args);

// Parses "a, b, c" (as validated by Patterns::List of Double) into numbers.
std::vector<double> parse_double_list(const std::string& s);
// Parses "a, b, c" (a Patterns::List or MultipleSelection value) into its trimmed entries.
std::vector<std::string> split_list(const std::string& s);

// Lists whose entries name result files or table rows: a repeated entry would run the same
// work twice and then collide on a file name; stop before any work (InvalidParameter).
void require_distinct(const std::string& parameter, const std::vector<double>& values);
void require_distinct(const std::string& parameter, const std::vector<std::string>& values);
// An empty selection would run nothing and write empty tables.
void require_nonempty(const std::string& parameter, std::size_t n, const std::string& allowed);

} // namespace periscale::workflows
