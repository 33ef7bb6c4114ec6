#include "core/envelope.hpp"

#include <algorithm>
#include <sstream>
#include <stdexcept>

namespace openmaster::core {

namespace {
std::string number(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}
bool named(const std::vector<std::string>& overrides, const EnvelopeValue& v) {
  return std::find(overrides.begin(), overrides.end(), v.field) != overrides.end() ||
         std::find(overrides.begin(), overrides.end(), v.element) != overrides.end();
}
}  // namespace

std::string describe_bound(const Bound& b) {
  if (b.unit == "bool") return b.min == b.max ? (b.min != 0.0 ? "true" : "false") : "any";
  return number(b.min) + " … " + number(b.max) + (b.unit.empty() ? "" : " " + b.unit);
}

std::string describe_value(double value, const Bound& b) {
  if (b.unit == "bool") return value != 0.0 ? "true" : "false";
  return number(value);
}

std::string describe_override(const UnsafeOverride& o) {
  return o.key + " = " + describe_value(o.value, o.bound) + " (outside its safety bound " +
         describe_bound(o.bound) + ": " + o.bound.reason + ")";
}

const std::vector<Bound>* Envelope::find(std::type_index type) const {
  for (const Entry& e : entries_) {
    if (e.type == type) return &e.bounds;
  }
  return nullptr;
}

namespace envelope_detail {

const Bound* match(const std::vector<Bound>* bounds, const std::string& key) {
  if (bounds == nullptr) return nullptr;
  for (const Bound& b : *bounds) {
    if (b.key == key) return &b;
  }
  return nullptr;
}

std::vector<UnsafeOverride> enforce(const std::vector<EnvelopeValue>& values,
                                    const std::vector<std::string>& overrides,
                                    const std::string& source) {
  std::vector<UnsafeOverride> used;
  std::string refused;
  for (const std::string& key : overrides) {
    const bool known = std::any_of(values.begin(), values.end(), [&](const EnvelopeValue& v) {
      return v.field == key || v.element == key;
    });
    if (!known) {
      refused += "\n" + source + ": unsafe_overrides names '" + key +
                 "', which is not a key with a safety bound in this configuration (docs/safety.md, "
                 "Safety envelope)";
    }
  }
  for (const EnvelopeValue& v : values) {
    if (v.inside()) continue;
    if (named(overrides, v)) {
      used.push_back({v.element, v.value, *v.bound});
      continue;
    }
    refused += "\n" + source + ": key '" + v.element + "' = " + describe_value(v.value, *v.bound) +
               " is outside its safety bound " + describe_bound(*v.bound) + ": " + v.bound->reason +
               " [" + v.bound->source + "]; a bench experiment that needs it " + "lists '" +
               v.field + "' under a top-level 'unsafe_overrides:'";
  }
  if (!refused.empty()) throw EnvelopeError(refused.substr(1));
  return used;
}

}  // namespace envelope_detail
}  // namespace openmaster::core
