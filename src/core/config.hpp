#pragma once
// Strict YAML configuration. A config is a plain struct with defaults and a visit() that names
// its fields once:
//
//   struct WristConfig {
//     double kt_nm_per_a = 0.0613;         // N·m/A
//     std::array<double, 2> sign = {1, 1};
//     Mode mode = Mode::kMotionGated;
//     template <class V> void visit(V& v) {
//       v("kt_nm_per_a", kt_nm_per_a);
//       v("sign", sign);
//       v.choice("mode", mode, {{"motion_gated", Mode::kMotionGated}, {"current_on",
//       Mode::kCurrentOn}});
//     }
//   };
//
// Loading starts from the defaults and overrides every key present. Unknown keys, wrong types,
// wrong sequence lengths and unknown choice names are errors (ConfigError) that name the file,
// the line, the key path and what was expected. to_yaml() writes a config back out.

#include <yaml-cpp/yaml.h>

#include <array>
#include <cstdint>
#include <initializer_list>
#include <limits>
#include <set>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace openmaster::core {

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

namespace config_detail {
template <typename T>
struct is_std_array : std::false_type {};
template <typename T, std::size_t N>
struct is_std_array<std::array<T, N>> : std::true_type {};
template <typename T>
struct is_std_vector : std::false_type {};
template <typename T, typename A>
struct is_std_vector<std::vector<T, A>> : std::true_type {};
std::string describe(const YAML::Node& node);
}  // namespace config_detail

class ConfigReader;
class ConfigWriter;

template <typename T>
concept Visitable = requires(T& t, ConfigReader& r) {
  t.visit(r);
};

// Reads one YAML map into a struct; created per nesting level.
class ConfigReader {
 public:
  ConfigReader(YAML::Node node, std::string file, std::string path);

  template <typename T>
  void operator()(const char* key, T& value) {
    seen_.insert(key);
    if (!node_.IsDefined() || node_.IsNull()) return;
    const YAML::Node child = node_[key];
    if (!child.IsDefined()) return;
    read(child, join(key), value);
  }

  template <typename E>
  void choice(const char* key, E& value, std::initializer_list<std::pair<const char*, E>> names) {
    seen_.insert(key);
    if (!node_.IsDefined() || node_.IsNull()) return;
    const YAML::Node child = node_[key];
    if (!child.IsDefined()) return;
    std::string allowed;
    if (child.IsScalar()) {
      const auto text = child.Scalar();
      for (const auto& [name, v] : names) {
        if (text == name) {
          value = v;
          return;
        }
      }
    }
    for (const auto& [name, v] : names) allowed += std::string(allowed.empty() ? "" : ", ") + name;
    fail(child, join(key), "one of {" + allowed + "}");
  }

  // Throws on keys that no visit() call named. Called by the loader after visit().
  void check_unknown_keys() const;

 private:
  std::string join(const char* key) const { return path_.empty() ? key : path_ + "." + key; }
  [[noreturn]] void fail(const YAML::Node& node, const std::string& path,
                         const std::string& expected) const;

  template <typename T>
  void read(const YAML::Node& node, const std::string& path, T& value) {
    using config_detail::is_std_array;
    using config_detail::is_std_vector;
    if constexpr (Visitable<T>) {
      if (!node.IsMap()) fail(node, path, "a map");
      ConfigReader sub(node, file_, path);
      value.visit(sub);
      sub.check_unknown_keys();
    } else if constexpr (is_std_array<T>::value) {
      if (!node.IsSequence() || node.size() != std::tuple_size_v<T>) {
        fail(node, path, "a sequence of " + std::to_string(std::tuple_size_v<T>) + " values");
      }
      for (std::size_t i = 0; i < value.size(); ++i) {
        read(node[i], path + "[" + std::to_string(i) + "]", value[i]);
      }
    } else if constexpr (is_std_vector<T>::value) {
      if (!node.IsSequence()) fail(node, path, "a sequence");
      T out(node.size());
      for (std::size_t i = 0; i < node.size(); ++i) {
        read(node[i], path + "[" + std::to_string(i) + "]", out[i]);
      }
      value = std::move(out);
    } else if constexpr (std::is_same_v<T, bool>) {
      if (!node.IsScalar()) fail(node, path, "true or false");
      const auto& s = node.Scalar();
      if (s == "true" || s == "True" || s == "yes") {
        value = true;
      } else if (s == "false" || s == "False" || s == "no") {
        value = false;
      } else {
        fail(node, path, "true or false");
      }
    } else if constexpr (std::is_integral_v<T>) {
      if (!node.IsScalar()) fail(node, path, "an integer");
      try {
        std::size_t used = 0;
        const auto& s = node.Scalar();
        if constexpr (std::is_signed_v<T>) {
          const long long v = std::stoll(s, &used, 0);
          if (used != s.size()) throw std::invalid_argument(s);
          if (v < static_cast<long long>(std::numeric_limits<T>::min()) ||
              v > static_cast<long long>(std::numeric_limits<T>::max())) {
            throw std::out_of_range(s);
          }
          value = static_cast<T>(v);
        } else {
          if (!s.empty() && s.front() == '-') throw std::out_of_range(s);
          const unsigned long long v = std::stoull(s, &used, 0);
          if (used != s.size()) throw std::invalid_argument(s);
          if (v > static_cast<unsigned long long>(std::numeric_limits<T>::max())) {
            throw std::out_of_range(s);
          }
          value = static_cast<T>(v);
        }
      } catch (const std::logic_error&) {
        fail(node, path, "an integer in range");
      }
    } else if constexpr (std::is_floating_point_v<T>) {
      if (!node.IsScalar()) fail(node, path, "a number");
      try {
        std::size_t used = 0;
        const auto& s = node.Scalar();
        const double v = std::stod(s, &used);
        if (used != s.size()) throw std::invalid_argument(s);
        value = static_cast<T>(v);
      } catch (const std::logic_error&) {
        fail(node, path, "a number");
      }
    } else if constexpr (std::is_same_v<T, std::string>) {
      if (!node.IsScalar()) fail(node, path, "a string");
      value = node.Scalar();
    } else {
      static_assert(sizeof(T) == 0, "unsupported config field type");
    }
  }

  YAML::Node node_;
  std::string file_;
  std::string path_;
  std::set<std::string> seen_;
};

// Writes a struct as YAML (used by calibration and `--dump-config`).
class ConfigWriter {
 public:
  explicit ConfigWriter(YAML::Emitter& out) : out_(out) {}

  template <typename T>
  void operator()(const char* key, T& value) {
    out_ << YAML::Key << key << YAML::Value;
    write(value);
  }
  template <typename E>
  void choice(const char* key, E& value, std::initializer_list<std::pair<const char*, E>> names) {
    out_ << YAML::Key << key << YAML::Value;
    for (const auto& [name, v] : names) {
      if (v == value) {
        out_ << name;
        return;
      }
    }
    out_ << YAML::Null;
  }

  template <typename T>
  void write(T& value) {
    using config_detail::is_std_array;
    using config_detail::is_std_vector;
    if constexpr (Visitable<T>) {
      out_ << YAML::BeginMap;
      value.visit(*this);
      out_ << YAML::EndMap;
    } else if constexpr (is_std_array<T>::value || is_std_vector<T>::value) {
      using Elem = typename T::value_type;
      if constexpr (Visitable<Elem>) {
        out_ << YAML::BeginSeq;
      } else {
        out_ << YAML::Flow << YAML::BeginSeq;
      }
      for (auto& e : value) write(e);
      out_ << YAML::EndSeq;
    } else if constexpr (std::is_same_v<T, bool>) {
      out_ << (value ? "true" : "false");
    } else if constexpr (std::is_floating_point_v<T>) {
      out_ << YAML::Precision(17) << static_cast<double>(value);
    } else {
      out_ << value;
    }
  }

 private:
  YAML::Emitter& out_;
};

// Takes the top-level `unsafe_overrides:` list (a sequence of key paths, core/envelope.hpp) out
// of `root` into `out`; ConfigError if it is not a sequence of strings.
void take_unsafe_overrides(YAML::Node& root, const std::string& source,
                           std::vector<std::string>& out);

// Applies the YAML text in `yaml` (named `source` in errors) onto `config`. With
// `unsafe_overrides`, a top-level `unsafe_overrides:` list is accepted and its keys appended
// there (without, it is an unknown key like any other).
template <Visitable T>
void apply_yaml(T& config, const std::string& yaml, const std::string& source,
                std::vector<std::string>* unsafe_overrides = nullptr) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml);
  } catch (const YAML::Exception& e) {
    throw ConfigError(source + ":" + std::to_string(e.mark.line + 1) + ":" +
                      std::to_string(e.mark.column + 1) + ": YAML syntax error: " + e.msg);
  }
  if (root.IsNull() || !root.IsDefined()) return;
  if (!root.IsMap()) {
    throw ConfigError(source + ": expected a map at the top level, got " +
                      config_detail::describe(root));
  }
  if (unsafe_overrides != nullptr) take_unsafe_overrides(root, source, *unsafe_overrides);
  ConfigReader reader(root, source, "");
  config.visit(reader);
  reader.check_unknown_keys();
}

// Reads a whole file (ConfigError naming the path if it cannot be read).
std::string read_config_file(const std::string& path);

// Applies a YAML file onto `config` (defaults stay for keys the file does not set).
template <Visitable T>
void apply_file(T& config, const std::string& path,
                std::vector<std::string>* unsafe_overrides = nullptr) {
  apply_yaml(config, read_config_file(path), path, unsafe_overrides);
}

// Loads a config: defaults, then the file.
template <Visitable T>
T load_file(const std::string& path) {
  T config{};
  apply_file(config, path);
  return config;
}

template <Visitable T>
std::string to_yaml(const T& config) {
  YAML::Emitter out;
  ConfigWriter writer(out);
  writer.write(const_cast<T&>(config));
  return std::string(out.c_str()) + "\n";
}

}  // namespace openmaster::core
