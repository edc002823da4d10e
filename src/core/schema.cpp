#include "rehab/core/schema.hpp"

#include <cmath>
#include <set>
#include <sstream>

#include "rehab/core/error.hpp"

namespace rehab::core {
namespace {

std::string num(double v) {
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  if (std::isnan(v)) return "nan";
  std::ostringstream s;
  s.precision(6);
  s << v;
  return s.str();
}

std::string show(const nlohmann::ordered_json& v) {
  if (v.is_number()) return num(v.get<double>());
  // replace: a value that reached here with bytes that are not UTF-8 (the fuzzer found a path
  // past the reader's check, crashes-found/crash-aaee824d...) is shown, not thrown from.
  std::string s = v.dump(-1, ' ', false, nlohmann::ordered_json::error_handler_t::replace);
  if (s.size() > 60) s = s.substr(0, 57) + "...";
  return s;
}

const char* kind_name(ValueKind k) {
  switch (k) {
    case ValueKind::kNumber:
      return "number";
    case ValueKind::kInteger:
      return "whole number";
    case ValueKind::kBoolean:
      return "true/false";
    case ValueKind::kText:
      return "text";
    case ValueKind::kChoice:
      return "one of";
    case ValueKind::kNumberList:
      return "list of numbers";
    case ValueKind::kIntegerList:
      return "list of whole numbers";
  }
  return "";
}

bool is_list(ValueKind k) {
  return k == ValueKind::kNumberList || k == ValueKind::kIntegerList;
}
bool is_integer(ValueKind k) {
  return k == ValueKind::kInteger || k == ValueKind::kIntegerList;
}

// A number's problems: empty if it is a finite number within range (and whole if asked).
std::string check_number(const nlohmann::ordered_json& v, const Range& r, bool whole) {
  if (!v.is_number()) return "expected a number, got " + show(v);
  const double d = v.get<double>();
  if (!std::isfinite(d)) return "must be finite, got " + show(v);
  if (whole && d != std::floor(d)) return "must be a whole number, got " + show(v);
  if (!r.contains(d)) return "must lie in " + r.describe() + ", got " + num(d);
  return "";
}

}  // namespace

bool Range::contains(double v) const {
  const bool above = lo_open ? v > lo : v >= lo;
  const bool below = hi_open ? v < hi : v <= hi;
  return above && below;  // false for NaN
}

std::string Range::describe() const {
  return std::string(lo_open || std::isinf(lo) ? "(" : "[") + num(lo) + ", " + num(hi) +
         (hi_open || std::isinf(hi) ? ")" : "]");
}

std::string Problem::describe() const {
  return ConfigError(source, key, reason).what();
}

Schema::Schema(std::vector<KeySpec> keys, std::vector<std::string> feature_docs)
    : keys_(std::move(keys)), feature_docs_(std::move(feature_docs)) {}

const KeySpec* Schema::find(const std::string& key) const {
  for (const auto& k : keys_)
    if (k.key == key) return &k;
  return nullptr;
}

bool Schema::is_table(const std::string& key) const {
  const std::string prefix = key + ".";
  for (const auto& k : keys_)
    if (k.key.rfind(prefix, 0) == 0) return true;
  return false;
}

std::vector<std::string> Schema::features_present(const ParamTree& tree) const {
  std::vector<std::string> out;
  for (const auto& k : keys_) {
    bool known = false;
    for (const auto& f : out) known = known || f == k.feature;
    if (!known && tree.has(k.key)) out.push_back(k.feature);
  }
  return out;
}

std::string Schema::check_value(const KeySpec& s, const nlohmann::ordered_json& v,
                                const SchemaDims& dims) const {
  switch (s.kind) {
    case ValueKind::kNumber:
    case ValueKind::kInteger:
      return check_number(v, s.range, is_integer(s.kind));
    case ValueKind::kBoolean:
      return v.is_boolean() ? "" : "expected true or false, got " + show(v);
    case ValueKind::kText:
      if (!v.is_string()) return "expected text, got " + show(v);
      if (v.get<std::string>().size() > 1000) return "text longer than 1000 characters";
      return "";
    case ValueKind::kChoice: {
      std::string all;
      for (const auto& c : s.choices) {
        if (v.is_string() && v.get<std::string>() == c) return "";
        all += (all.empty() ? "'" : ", '") + c + "'";
      }
      return "expected one of " + all + ", got " + show(v);
    }
    case ValueKind::kNumberList:
    case ValueKind::kIntegerList: {
      if (s.length == LengthRule::kOneOrPerTaskAxis && v.is_number())
        return check_number(v, s.range, is_integer(s.kind));
      if (!v.is_array()) return "expected a list of numbers like [1.0, 2.0], got " + show(v);
      const int n = static_cast<int>(v.size());
      int want = -1;
      std::string what;
      if (s.length == LengthRule::kPerJoint && dims.joints > 0) {
        want = dims.joints;
        what = " (one per joint)";
      } else if ((s.length == LengthRule::kPerTaskAxis ||
                  s.length == LengthRule::kOneOrPerTaskAxis) &&
                 dims.task_axes > 0) {
        want = dims.task_axes;
        what = " (one per task axis)";
      } else if (s.length == LengthRule::kFixed) {
        want = s.min_len;
      }
      if (want >= 0 && n != want)
        return "expected " + std::to_string(want) + " entries" + what + ", got " +
               std::to_string(n);
      if (s.length == LengthRule::kBounded && (n < s.min_len || n > s.max_len))
        return "expected " + std::to_string(s.min_len) + " to " + std::to_string(s.max_len) +
               " entries, got " + std::to_string(n);
      for (int i = 0; i < n; ++i) {
        const std::string e = check_number(v[i], s.range, is_integer(s.kind));
        if (!e.empty()) return "entry " + std::to_string(i) + " " + e;
      }
      return "";
    }
  }
  return "";
}

void Schema::validate(const ParamTree& tree, const SchemaDims& dims,
                      std::vector<Problem>& problems) const {
  auto add = [&](const std::string& key, const std::string& reason) {
    problems.push_back({tree.origin(key), key, reason});
  };
  // Unknown keys, and values where tables belong (and the reverse).
  std::vector<std::pair<std::string, const nlohmann::ordered_json*>> todo = {{"", &tree.json()}};
  while (!todo.empty()) {
    auto [prefix, node] = todo.back();
    todo.pop_back();
    for (auto it = node->begin(); it != node->end(); ++it) {
      const std::string key = prefix.empty() ? it.key() : prefix + "." + it.key();
      if (find(key)) {
        if (it->is_object()) add(key, "expected a value, got a table");
        continue;
      }
      if (!is_table(key)) {
        add(key, "unknown key (misspelt, or not a parameter of rehab; see docs/CONFIG.md)");
        continue;
      }
      if (!it->is_object()) {
        add(key, "expected a table of keys, got " + show(*it));
        continue;
      }
      todo.push_back({key, &*it});
    }
  }
  const auto present = features_present(tree);
  auto has_feature = [&](const std::string& f) {
    if (f == "device") return true;
    for (const auto& p : present)
      if (p == f) return true;
    return false;
  };
  for (const auto& s : keys_) {
    const auto* v = tree.find(s.key);
    if (!v) {
      if (s.required && has_feature(s.feature))
        add(s.key, s.feature == "device"
                       ? "missing (every device file needs it)"
                       : "missing (needed by the '" + s.feature + "' block, which this file has)");
      continue;
    }
    if (v->is_object()) continue;  // reported above
    const std::string e = check_value(s, *v, dims);
    if (!e.empty()) add(s.key, e);
  }
}

std::string Schema::markdown(const std::string& title, const std::string& intro) const {
  std::ostringstream md;
  md << "# " << title << "\n\n" << intro << "\n";
  std::vector<std::string> order;
  for (const auto& k : keys_) {
    bool seen = false;
    for (const auto& f : order) seen = seen || f == k.feature;
    if (!seen) order.push_back(k.feature);
  }
  for (const auto& f : order) {
    md << "\n## " << f << "\n\n";
    for (const auto& d : feature_docs_)
      if (d.rfind(f + ": ", 0) == 0) md << d.substr(f.size() + 2) << "\n\n";
    md << "| key | type | unit | allowed | length | required | meaning |\n"
       << "|---|---|---|---|---|---|---|\n";
    for (const auto& k : keys_) {
      if (k.feature != f) continue;
      std::string type = kind_name(k.kind);
      std::string allowed;
      if (k.kind == ValueKind::kChoice) {
        for (const auto& c : k.choices) allowed += (allowed.empty() ? "`" : ", `") + c + "`";
      } else if (k.kind != ValueKind::kBoolean && k.kind != ValueKind::kText) {
        allowed = k.range.describe();
      }
      std::string len = "-";
      if (is_list(k.kind)) {
        switch (k.length) {
          case LengthRule::kPerJoint:
            len = "per joint";
            break;
          case LengthRule::kPerTaskAxis:
            len = "per task axis";
            break;
          case LengthRule::kOneOrPerTaskAxis:
            len = "one, or per task axis";
            break;
          case LengthRule::kFixed:
            len = std::to_string(k.min_len);
            break;
          case LengthRule::kBounded:
            len = std::to_string(k.min_len) + " to " + std::to_string(k.max_len);
            break;
          default:
            break;
        }
      }
      md << "| `" << k.key << "` | " << type << " | " << (k.unit.empty() ? "" : k.unit) << " | "
         << allowed << " | " << len << " | " << (k.required ? "yes" : "no") << " | " << k.doc
         << " |\n";
    }
  }
  return md.str();
}

void throw_if_any(const std::vector<Problem>& problems) {
  if (problems.empty()) return;
  if (problems.size() == 1)
    throw ConfigError(problems[0].source, problems[0].key, problems[0].reason);
  std::string all = std::to_string(problems.size()) + " problems:";
  for (const auto& p : problems) all += "\n  " + p.describe();
  throw ConfigError("", "", all);
}

}  // namespace rehab::core
