#pragma once
// The safety envelope of a configuration: hard bounds on the values that keep the hardware and
// the patient safe (stale windows, torque and current limits, thermal cut-off, …), checked on the
// *effective* configuration (defaults + file) before anything starts.
//
//   core::Envelope env;                                   // one table, built once per program
//   env.add<leader::WristConfig>("leader::WristConfig",
//       {{"current_limit_a", 0.01, 1.5, "A", "paper: 1.5 A per axis", "paper §III-C"}});
//
//   std::vector<std::string> named;                       // the file's `unsafe_overrides:`
//   core::apply_file(config, path, &named);
//   auto used = core::enforce_envelope(config, env, named, path);   // throws EnvelopeError
//
// A bound belongs to a config struct type and names a field of it (optionally one element,
// "torque_limit_nm[3]"); the check walks the config with the same visit() the loader uses, so
// every occurrence of the type is checked under its full YAML path ("right.arm.torque_limit_nm[0]",
// "devices.hands[1].wrist[0].current_limit_a"). A value outside its bound is refused with the key,
// the value, the bound and why, unless the file's top-level `unsafe_overrides:` list names the key
// (the field path, or the element path); then it is returned as an UnsafeOverride for the command
// to log and record. Overrides naming a key that has no bound are refused (typos do not pass).

#include <cstddef>
#include <string>
#include <type_traits>
#include <typeindex>
#include <typeinfo>
#include <utility>
#include <vector>

#include "core/config.hpp"

namespace openmaster::core {

// One hard bound: min ≤ value ≤ max (booleans count as 0/1).
struct Bound {
  std::string key;  // field of the struct, or one element of it: "torque_limit_nm[3]"
  double min = 0.0;
  double max = 0.0;
  std::string unit;    // "s", "N·m", "A", "°C", "" (dimensionless), "bool" (0/1)
  std::string reason;  // one line: why a value beyond it is unsafe
  std::string source;  // where the number comes from (paper, reference section, hardware)
};

// One bound that a value of the effective configuration is checked against.
struct EnvelopeValue {
  std::string field;    // full path of the field: right.arm.torque_limit_nm
  std::string element;  // full path of the value: right.arm.torque_limit_nm[0] (= field if scalar)
  double value = 0.0;
  const Bound* bound = nullptr;
  [[nodiscard]] bool inside() const { return value >= bound->min && value <= bound->max; }
};

// A value outside its bound that `unsafe_overrides:` let through.
struct UnsafeOverride {
  std::string key;  // element path (right.arm.torque_limit_nm[0])
  double value = 0.0;
  Bound bound;
};

// Thrown when a value is outside its bound and not overridden (exit code 2 in the commands).
class EnvelopeError : public ConfigError {
 public:
  using ConfigError::ConfigError;
};

// "0.005 … 0.02 s"; "true" for a boolean bound (unit "bool", min = max = 1).
std::string describe_bound(const Bound& b);
// The value as the file writes it: "0.04", "false" (a boolean bound).
std::string describe_value(double value, const Bound& b);
// One line per override: "key = value (bound min … max unit: reason)".
std::string describe_override(const UnsafeOverride& o);

// The table: bounds per config struct type.
class Envelope {
 public:
  struct Entry {
    std::type_index type;
    std::string type_name;  // for the docs and messages ("leader::WristConfig")
    std::vector<Bound> bounds;
  };

  // Registers the bounds of struct T. Throws std::logic_error if a bound names no numeric or
  // boolean field of T (walked on a default T), or if T is registered twice.
  template <Visitable T>
  Envelope& add(std::string type_name, std::vector<Bound> bounds);

  [[nodiscard]] const std::vector<Bound>* find(std::type_index type) const;
  [[nodiscard]] const std::vector<Entry>& entries() const { return entries_; }

 private:
  std::vector<Entry> entries_;
};

namespace envelope_detail {
const Bound* match(const std::vector<Bound>* bounds, const std::string& key);

// Walks a config struct with its visit(), collecting every bounded value under its full path.
class Walker {
 public:
  Walker(const Envelope& env, std::vector<EnvelopeValue>& out, std::string path,
         const std::vector<Bound>* bounds)
      : env_(env), out_(out), path_(std::move(path)), bounds_(bounds) {}

  template <typename T>
  void operator()(const char* key, T& value) {
    walk(join(key), key, value);
  }
  template <typename E>
  void choice(const char* /*key*/, E& /*value*/,
              std::initializer_list<std::pair<const char*, E>> /*names*/) {}

  template <typename T>
  void walk_struct(const std::string& path, T& value) {
    Walker sub(env_, out_, path, env_.find(std::type_index(typeid(T))));
    value.visit(sub);
  }

 private:
  [[nodiscard]] std::string join(const char* key) const {
    return path_.empty() ? key : path_ + "." + key;
  }
  void leaf(const std::string& field, const std::string& element, const std::string& key,
            double v) {
    if (const Bound* b = match(bounds_, key)) out_.push_back({field, element, v, b});
  }

  template <typename T>
  void walk(const std::string& path, const std::string& key, T& value) {
    using config_detail::is_std_array;
    using config_detail::is_std_vector;
    if constexpr (Visitable<T>) {
      walk_struct(path, value);
    } else if constexpr (is_std_array<T>::value || is_std_vector<T>::value) {
      using Elem = typename T::value_type;
      for (std::size_t i = 0; i < value.size(); ++i) {
        const std::string idx = "[" + std::to_string(i) + "]";
        if constexpr (Visitable<Elem>) {
          walk_struct(path + idx, value[i]);
        } else if constexpr (std::is_arithmetic_v<Elem>) {
          const Bound* b = match(bounds_, key + idx);
          if (b == nullptr) b = match(bounds_, key);
          if (b != nullptr) out_.push_back({path, path + idx, static_cast<double>(value[i]), b});
        }
      }
    } else if constexpr (std::is_arithmetic_v<T>) {
      leaf(path, path, key, static_cast<double>(value));
    }
  }

  const Envelope& env_;
  std::vector<EnvelopeValue>& out_;
  std::string path_;
  const std::vector<Bound>* bounds_;
};

// The non-template part of enforce_envelope().
std::vector<UnsafeOverride> enforce(const std::vector<EnvelopeValue>& values,
                                    const std::vector<std::string>& overrides,
                                    const std::string& source);
}  // namespace envelope_detail

// Every bounded value of `config` with its full path (in visit order).
template <Visitable T>
std::vector<EnvelopeValue> envelope_values(const T& config, const Envelope& env) {
  std::vector<EnvelopeValue> out;
  envelope_detail::Walker w(env, out, "", nullptr);
  w.walk_struct("", const_cast<T&>(config));
  return out;
}

// Checks the effective config. Values outside their bound throw EnvelopeError (one line per key:
// key, value, bound, why, and how to override) unless `overrides` names the key; the overridden
// ones are returned. An override naming a key without a bound throws EnvelopeError too.
// `source` prefixes the messages (the file).
template <Visitable T>
std::vector<UnsafeOverride> enforce_envelope(const T& config, const Envelope& env,
                                             const std::vector<std::string>& overrides,
                                             const std::string& source) {
  return envelope_detail::enforce(envelope_values(config, env), overrides, source);
}

template <Visitable T>
Envelope& Envelope::add(std::string type_name, std::vector<Bound> bounds) {
  const std::type_index type(typeid(T));
  if (find(type) != nullptr) throw std::logic_error("Envelope: " + type_name + " added twice");
  Envelope own;
  own.entries_.push_back({type, type_name, bounds});
  std::vector<EnvelopeValue> values;
  envelope_detail::Walker w(own, values, "", nullptr);
  T probe{};
  w.walk_struct("", probe);
  for (const Bound& b : own.entries_.front().bounds) {
    bool used = false;
    for (const EnvelopeValue& v : values) used = used || v.bound->key == b.key;
    if (!used) {
      throw std::logic_error("Envelope: " + type_name + " has no numeric field '" + b.key + "'");
    }
    if (!(b.min <= b.max)) throw std::logic_error("Envelope: " + type_name + "." + b.key);
  }
  entries_.push_back({type, std::move(type_name), std::move(bounds)});
  return *this;
}

}  // namespace openmaster::core
