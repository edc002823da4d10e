#include "rehab/core/yaml.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <yaml-cpp/depthguard.h>
#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/exceptions.h>
#include <yaml-cpp/mark.h>
#include <yaml-cpp/parser.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <sstream>
#include <vector>

#include "rehab/core/error.hpp"
#include "rehab/core/number_text.hpp"

namespace rehab::core {
namespace {

std::string at_line(const YAML::Mark& m) {
  return m.is_null() ? std::string() : ":" + std::to_string(m.line + 1);
}

nlohmann::ordered_json scalar_to_json(const std::string& tag, const std::string& s) {
  if (tag == "!") return s;  // quoted: always a string
  if (s == "null" || s == "~" || s.empty()) return nullptr;
  if (s == "true" || s == "True") return true;
  if (s == "false" || s == "False") return false;
  // A number only if the whole scalar parses as one (nan and inf included: the schema refuses
  // non-finite values with a clear message, rather than reading "nan" as text).
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(s.c_str(), &end);
  if (end != s.c_str() && *end == '\0' && s.find_first_of("xX") == std::string::npos) return v;
  return s;
}

// Offset of the first byte that is not part of well-formed UTF-8, or npos.
size_t invalid_utf8_at(const std::string& s) {
  size_t i = 0;
  while (i < s.size()) {
    const auto c = static_cast<unsigned char>(s[i]);
    int len = c < 0x80 ? 1 : (c >> 5) == 0x6 ? 2 : (c >> 4) == 0xE ? 3 : (c >> 3) == 0x1E ? 4 : 0;
    if (len == 0 || (len == 2 && c < 0xC2) || i + len > s.size()) return i;
    for (int k = 1; k < len; ++k)
      if ((static_cast<unsigned char>(s[i + k]) >> 6) != 0x2) return i;
    i += len;
  }
  return std::string::npos;
}

class JsonBuilder : public YAML::EventHandler {
 public:
  explicit JsonBuilder(std::string source) : source_(std::move(source)) {}

  void OnDocumentStart(const YAML::Mark& m) override {
    if (++documents_ > 1) fail(m, "", "only one YAML document is allowed");
  }
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark& m, YAML::anchor_t a) override {
    check_anchor(m, a);
    add(m, nullptr);
  }
  void OnAlias(const YAML::Mark& m, YAML::anchor_t) override {
    fail(m, current_key(), "YAML aliases (*name) are not allowed in parameter files");
  }
  void OnAnchor(const YAML::Mark& m, const std::string&) override {
    fail(m, current_key(), "YAML anchors (&name) are not allowed in parameter files");
  }
  void OnScalar(const YAML::Mark& m, const std::string& tag, YAML::anchor_t a,
                const std::string& value) override {
    check_anchor(m, a);
    check_tag(m, tag);
    if (invalid_utf8_at(value) != std::string::npos) {
      const bool is_key = !stack_.empty() && stack_.back().is_map && !stack_.back().have_key;
      fail(m, is_key ? stack_.back().path : current_key(),
           is_key ? "a key is not valid UTF-8 text" : "not valid UTF-8 text");
    }
    if (!stack_.empty() && stack_.back().is_map && !stack_.back().have_key) {
      Frame& f = stack_.back();
      if (f.value->contains(value))
        fail(m, join(f.path, value), "duplicate key (each key may appear once)");
      f.key = value;
      f.have_key = true;
      doc_.key_lines[join(f.path, value)] = m.line + 1;
      return;
    }
    // A plain decimal number that overflows or underflows would be read as inf or as 0 (or a
    // denormal), another number than the one written: refused as the CLI's options refuse it
    // (core/number_text.hpp).
    std::string why;
    if (tag != "!" && looks_decimal(value) && !parse_decimal(value, &why))
      fail(m, current_key(), why);
    add(m, scalar_to_json(tag, value));
  }
  void OnSequenceStart(const YAML::Mark& m, const std::string& tag, YAML::anchor_t a,
                       YAML::EmitterStyle::value) override {
    check_anchor(m, a);
    check_tag(m, tag);
    open(m, nlohmann::ordered_json::array(), false);
  }
  void OnSequenceEnd() override { stack_.pop_back(); }
  void OnMapStart(const YAML::Mark& m, const std::string& tag, YAML::anchor_t a,
                  YAML::EmitterStyle::value) override {
    check_anchor(m, a);
    check_tag(m, tag);
    open(m, nlohmann::ordered_json::object(), true);
  }
  void OnMapEnd() override { stack_.pop_back(); }

  YamlDocument take() { return std::move(doc_); }

 private:
  struct Frame {
    nlohmann::ordered_json* value;
    bool is_map;
    std::string path;  // dotted path of this container
    std::string key;   // pending key of a map
    bool have_key = false;
  };

  static std::string join(const std::string& a, const std::string& b) {
    return a.empty() ? b : a + "." + b;
  }
  std::string current_key() const {
    if (stack_.empty()) return "";
    const Frame& f = stack_.back();
    return f.is_map && f.have_key ? join(f.path, f.key) : f.path;
  }
  [[noreturn]] void fail(const YAML::Mark& m, const std::string& key,
                         const std::string& reason) const {
    throw ConfigError(m.is_null() ? source_ : source_ + ":" + std::to_string(m.line + 1), key,
                      reason);
  }
  void check_anchor(const YAML::Mark& m, YAML::anchor_t a) const {
    if (a != YAML::NullAnchor)
      fail(m, current_key(), "YAML anchors (&name) are not allowed in parameter files");
  }
  void check_tag(const YAML::Mark& m, const std::string& tag) const {
    if (!(tag.empty() || tag == "?" || tag == "!"))
      fail(m, current_key(), "YAML tags ('" + tag + "') are not allowed in parameter files");
  }
  void count(const YAML::Mark& m) {
    if (++nodes_ > kMaxYamlNodes)
      fail(m, "", "more than " + std::to_string(kMaxYamlNodes) + " values (limit)");
  }
  // Places a finished value into the current container; returns where it went.
  nlohmann::ordered_json* add(const YAML::Mark& m, nlohmann::ordered_json v) {
    count(m);
    if (stack_.empty()) {
      if (have_root_) fail(m, "", "only one YAML document is allowed");
      have_root_ = true;
      doc_.root = std::move(v);
      return &doc_.root;
    }
    Frame& f = stack_.back();
    if (f.is_map) {
      if (!f.have_key) fail(m, f.path, "keys must be plain text, not lists or tables");
      f.have_key = false;
      auto& slot = (*f.value)[f.key];
      slot = std::move(v);
      return &slot;
    }
    f.value->push_back(std::move(v));
    return &f.value->back();
  }
  void open(const YAML::Mark& m, nlohmann::ordered_json empty, bool is_map) {
    if (static_cast<int>(stack_.size()) >= kMaxYamlDepth)
      fail(m, current_key(), "nested deeper than " + std::to_string(kMaxYamlDepth) + " levels");
    std::string path;
    if (!stack_.empty()) {
      const Frame& f = stack_.back();
      path = f.is_map ? join(f.path, f.key) : f.path + "." + std::to_string(f.value->size());
    }
    nlohmann::ordered_json* slot = add(m, std::move(empty));
    stack_.push_back(Frame{slot, is_map, path, std::string(), false});
  }

  std::string source_;
  YamlDocument doc_;
  std::vector<Frame> stack_;
  int documents_ = 0;
  int nodes_ = 0;
  bool have_root_ = false;
};

std::string errno_reason(int err) {
  return plain_errno_reason(err);
}

}  // namespace

YamlDocument parse_yaml_strict(const std::string& text, const std::string& source) {
  if (text.size() > kMaxYamlBytes)
    throw ConfigError(source, "", "larger than " + std::to_string(kMaxYamlBytes) + " bytes");
  if (text.find('\0') != std::string::npos)
    throw ConfigError(source, "", "contains a NUL byte: not a text file");

  std::istringstream in(text);
  JsonBuilder builder(source);
  try {
    YAML::Parser parser(in);
    while (parser.HandleNextDocument(builder)) {
    }
  } catch (const YAML::DeepRecursion& e) {
    throw ConfigError(source + at_line(e.mark), "", "nested too deeply");
  } catch (const YAML::Exception& e) {
    throw ConfigError(source + at_line(e.mark), "", "YAML syntax error: " + e.msg);
  }
  // Scalars were checked with their keys; what is left (comments) is checked here.
  if (const size_t bad = invalid_utf8_at(text); bad != std::string::npos)
    throw ConfigError(
        source + ":" + std::to_string(1 + std::count(text.begin(), text.begin() + bad, '\n')), "",
        "not valid UTF-8 text (byte " + std::to_string(bad) + ")");
  return builder.take();
}

std::string read_text_file(const std::string& path, size_t max_bytes) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) throw ConfigError(path, "", errno_reason(errno));
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    const int err = errno;
    ::close(fd);
    throw ConfigError(path, "", errno_reason(err));
  }
  if (S_ISDIR(st.st_mode)) {
    ::close(fd);
    throw ConfigError(path, "", "is a folder, not a file");
  }
  if (!S_ISREG(st.st_mode)) {
    ::close(fd);
    throw ConfigError(path, "", "is not a regular file");
  }
  if (static_cast<size_t>(st.st_size) > max_bytes) {
    ::close(fd);
    throw ConfigError(path, "",
                      "larger than " + std::to_string(max_bytes) + " bytes (limit for this file)");
  }
  std::string text(static_cast<size_t>(st.st_size), '\0');
  size_t got = 0;
  while (got < text.size()) {
    const ssize_t k = ::read(fd, text.data() + got, text.size() - got);
    if (k < 0 && errno == EINTR) continue;
    if (k < 0) {
      const int err = errno;
      ::close(fd);
      throw ConfigError(path, "", errno_reason(err));
    }
    if (k == 0) break;
    got += static_cast<size_t>(k);
  }
  ::close(fd);
  text.resize(got);
  return text;
}

YamlDocument read_yaml_file(const std::string& path) {
  YamlDocument doc = parse_yaml_strict(read_text_file(path, kMaxYamlBytes), path);
  if (!doc.root.is_object()) throw ConfigError(path, "", "the top level must be a mapping of keys");
  return doc;
}

}  // namespace rehab::core
