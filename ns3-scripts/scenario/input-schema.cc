/*
 * SPDX-License-Identifier: GPL-2.0-only
 */
#include "input-schema.h"

#include "input-schemas.h" // generated from the schema files (CMakeLists.txt)

#include "ns3/log.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace ns3
{

NS_LOG_COMPONENT_DEFINE("VtopaInputSchema");

namespace vtopa
{

using json = nlohmann::json;

namespace
{

/// A bound as scenes/schema.py prints it: integers whole, other numbers as %g.
std::string
Bound(double x, bool integer)
{
    if (integer)
    {
        return std::to_string(static_cast<long long>(x));
    }
    std::ostringstream os;
    os << x;
    return os.str();
}

std::string
Join(const json& names)
{
    std::string list;
    for (const auto& n : names)
    {
        list += (list.empty() ? "" : ", ") + n.get<std::string>();
    }
    return list;
}

} // namespace

FieldError::FieldError(std::string field, std::string problem)
    : std::runtime_error(field + ": " + problem),
      m_field(std::move(field)),
      m_problem(std::move(problem))
{
}

const std::string&
FieldError::Field() const
{
    return m_field;
}

const std::string&
FieldError::Problem() const
{
    return m_problem;
}

InputSchema::InputSchema(const char* text)
    : m_doc(json::parse(text))
{
}

const InputSchema&
InputSchema::Scene()
{
    static const InputSchema schema(kSceneSchemaJson);
    return schema;
}

const InputSchema&
InputSchema::Run()
{
    static const InputSchema schema(kRunSchemaJson);
    return schema;
}

std::string
InputSchema::Snippet(const json& v)
{
    std::string s = v.dump(-1, ' ', false, json::error_handler_t::replace);
    return s.size() > 60 ? s.substr(0, 57) + "..." : s;
}

std::string
InputSchema::Printable(const std::string& text)
{
    std::string out;
    char escape[16];
    for (size_t i = 0; i < text.size();)
    {
        const auto c = static_cast<unsigned char>(text[i]);
        size_t n = c < 0x80 ? 1 : (c >> 5) == 0x6 ? 2 : (c >> 4) == 0xe ? 3 : (c >> 3) == 0x1e ? 4 : 0;
        uint32_t cp = n == 1 ? c : n == 2 ? c & 0x1f : n == 3 ? c & 0x0f : c & 0x07;
        bool valid = n > 0 && i + n <= text.size();
        for (size_t k = 1; valid && k < n; ++k)
        {
            const auto cc = static_cast<unsigned char>(text[i + k]);
            valid = (cc >> 6) == 0x2;
            cp = (cp << 6) | (cc & 0x3f);
        }
        if (!valid)
        {
            std::snprintf(escape, sizeof(escape), "\\x%02x", c);
            out += escape;
            ++i;
            continue;
        }
        const bool unsafe = cp < 0x20 || (cp >= 0x7f && cp <= 0x9f) || cp == 0x200e || cp == 0x200f ||
                            cp == 0x2028 || cp == 0x2029 || (cp >= 0x202a && cp <= 0x202e) ||
                            (cp >= 0x2066 && cp <= 0x2069) || cp == 0xfeff ||
                            (cp >= 0xd800 && cp <= 0xdfff);
        if (unsafe)
        {
            std::snprintf(escape, sizeof(escape), "\\u%04x", cp);
            out += escape;
        }
        else
        {
            out.append(text, i, n);
        }
        i += n;
    }
    return out;
}

std::string
InputSchema::TypeName(const json& v)
{
    if (v.is_null())
    {
        return "null";
    }
    if (v.is_boolean())
    {
        return "a boolean";
    }
    if (v.is_number())
    {
        return "a number";
    }
    if (v.is_string())
    {
        return "a string";
    }
    if (v.is_array())
    {
        return "a list";
    }
    return "an object";
}

void
InputSchema::CheckFields(const json& obj, const std::string& level, const std::string& where) const
{
    const json& fields = m_doc.at("fields").at(level);
    const json& required = fields.at("required");
    json known = required;
    for (const auto& f : fields.at("optional"))
    {
        known.push_back(f);
    }
    for (auto it = obj.begin(); it != obj.end(); ++it)
    {
        if (std::find(known.begin(), known.end(), it.key()) == known.end())
        {
            NS_LOG_LOGIC("unknown field " << it.key() << " in " << level);
            throw FieldError(where + it.key().substr(0, 60),
                             "unknown field (a typo?); known fields here: " + Join(known) +
                                 "; fix the name or remove it");
        }
    }
    for (const auto& r : required)
    {
        if (!obj.contains(r.get<std::string>()))
        {
            throw FieldError(where + r.get<std::string>(),
                             "missing; add this field (required: " + Join(required) + ")");
        }
    }
    if (!fields.contains("one_of"))
    {
        return;
    }
    for (const auto& group : fields.at("one_of"))
    {
        std::string names;
        size_t given = 0;
        for (const auto& f : group)
        {
            names += (names.empty() ? "" : " / ") + f.get<std::string>();
            given += obj.contains(f.get<std::string>()) ? 1 : 0;
        }
        if (given != 1)
        {
            throw FieldError(where + names, std::string(given == 0 ? "missing" : "given together") +
                                                "; give exactly one of " + Join(group));
        }
    }
}

void
InputSchema::CheckObject(const json& obj, const std::string& level, const std::string& where) const
{
    CheckFields(obj, level, where);
    for (auto it = obj.begin(); it != obj.end(); ++it)
    {
        CheckValue(Describe(level, it.key()), it.value(), where + it.key());
    }
}

void
InputSchema::CheckNumber(const json& desc, const json& v, const std::string& field) const
{
    const bool integer = desc.at("type") == "integer";
    if (!v.is_number() || v.is_boolean())
    {
        throw FieldError(field, "expected a number, got " + TypeName(v) + " " + Snippet(v));
    }
    const double x = v.get<double>();
    if (!std::isfinite(x))
    {
        throw FieldError(field, "is not a finite number; give a finite value");
    }
    if (integer && std::floor(x) != x)
    {
        throw FieldError(field, "expected an integer, got " + Snippet(v));
    }
    const std::string what = desc.value("what", "the value");
    if (desc.contains("enum"))
    {
        std::string list;
        for (const auto& e : desc.at("enum"))
        {
            if (e.get<double>() == x)
            {
                return;
            }
            list += (list.empty() ? "" : ", ") + Bound(e.get<double>(), integer);
        }
        throw FieldError(field, "is " + Snippet(v) + "; " + what + " must be one of: " + list);
    }
    if (desc.value("or_zero", false) && x == 0)
    {
        return;
    }
    const double hi = desc.at("max").get<double>();
    if (desc.contains("above"))
    {
        const double above = desc.at("above").get<double>();
        if (!(above < x && x <= hi))
        {
            throw FieldError(field, "is " + Snippet(v) + "; " + what + " must be > " +
                                        Bound(above, integer) + " and at most " + Bound(hi, integer));
        }
        return;
    }
    const double lo = desc.at("min").get<double>();
    if (!(lo <= x && x <= hi))
    {
        throw FieldError(field, "is " + Snippet(v) + "; " + what + " must be " +
                                    (integer ? "an integer " : "") + "in [" + Bound(lo, integer) +
                                    ", " + Bound(hi, integer) + "]" +
                                    (desc.value("or_zero", false) ? ", or 0" : ""));
    }
}

void
InputSchema::CheckValue(const json& desc, const json& v, const std::string& field) const
{
    const std::string type = desc.at("type");
    if (type == "any")
    {
        return;
    }
    if (type == "number" || type == "integer")
    {
        CheckNumber(desc, v, field);
    }
    else if (type == "string" || type == "format")
    {
        if (!v.is_string())
        {
            throw FieldError(field, "expected a string, got " + TypeName(v) + " " + Snippet(v));
        }
        if (desc.contains("enum"))
        {
            const json& allowed = desc.at("enum");
            if (std::find(allowed.begin(), allowed.end(), v) != allowed.end())
            {
                return;
            }
            if (type == "format")
            {
                throw FieldError(field, "unknown format " + Snippet(v) + "; this program reads '" +
                                            allowed.at(0).get<std::string>() + "'");
            }
            throw FieldError(field, "is " + Snippet(v) + "; " + desc.value("what", "it") +
                                        " must be one of: " + Join(allowed));
        }
    }
    else if (type == "point3")
    {
        if (!v.is_array() || v.size() != 3)
        {
            throw FieldError(field, "expected a list of 3 numbers [x, y, z], got " + Snippet(v));
        }
        json component = desc;
        component["type"] = "number";
        for (size_t k = 0; k < 3; ++k)
        {
            CheckNumber(component, v[k], field + "[" + std::to_string(k) + "]");
        }
    }
    else if (type == "object")
    {
        if (!v.is_object())
        {
            throw FieldError(field, "expected an object, got " + TypeName(v) + " " + Snippet(v));
        }
        CheckObject(v, desc.at("object"), field + ".");
    }
    else if (type == "map")
    {
        if (!v.is_object())
        {
            throw FieldError(field, "expected an object {\"UE id\": value, ...}, got " +
                                        TypeName(v) + " " + Snippet(v));
        }
        for (auto it = v.begin(); it != v.end(); ++it)
        {
            CheckValue(desc.at("values"), it.value(), field + "." + it.key().substr(0, 60));
        }
    }
    else if (type == "boolean")
    {
        if (!v.is_boolean())
        {
            throw FieldError(field, "expected true or false, got " + TypeName(v) + " " + Snippet(v));
        }
    }
    else if (type == "list")
    {
        if (!v.is_array())
        {
            throw FieldError(field, "expected a list, got " + TypeName(v) + " " + Snippet(v));
        }
        const auto lo = desc.at("min_items").get<std::size_t>();
        const auto hi = desc.at("max_items").get<std::size_t>();
        if (v.size() < lo || v.size() > hi)
        {
            throw FieldError(field, "has " + std::to_string(v.size()) + " items; " +
                                        desc.value("what", "it") + " must have " + std::to_string(lo) +
                                        " to " + std::to_string(hi));
        }
        for (std::size_t k = 0; k < v.size(); ++k)
        {
            CheckValue(desc.at("item"), v[k], field + "[" + std::to_string(k) + "]");
        }
    }
    else if (type == "scene")
    {
        if (!(v.is_string() && !v.get<std::string>().empty()) && !v.is_object())
        {
            throw FieldError(field, "expected a path to a scene file or an inline scene object, got " +
                                        TypeName(v) + " " + Snippet(v));
        }
    }
    else
    {
        throw std::logic_error("schema: unknown type '" + type + "' of " + field);
    }
}

const json&
InputSchema::Get(const json& obj, const std::string& level, const std::string& field) const
{
    auto it = obj.find(field);
    return it != obj.end() ? *it : Describe(level, field).at("default");
}

double
InputSchema::Limit(const std::string& name) const
{
    return m_doc.at("limits").at(name).get<double>();
}

const json&
InputSchema::Describe(const std::string& level, const std::string& field) const
{
    return m_doc.at("values").at(level).at(field);
}

} // namespace vtopa
} // namespace ns3
