/*
 * SPDX-License-Identifier: GPL-2.0-only
 *
 * The fields, types and ranges of the input formats (vtopa-scene/1,
 * vtopa-run/1), from the schema files the Python readers read too.
 */
#ifndef VTOPA_INPUT_SCHEMA_H
#define VTOPA_INPUT_SCHEMA_H

#include <nlohmann/json.hpp>

#include <stdexcept>
#include <string>

namespace ns3
{
namespace vtopa
{

/// A field that breaks its schema, and what is wrong with it.
class FieldError : public std::runtime_error
{
  public:
    FieldError(std::string field, std::string problem);
    const std::string& Field() const;
    const std::string& Problem() const;

  private:
    std::string m_field;
    std::string m_problem;
};

/**
 * \brief One input format's schema file, compiled in at build time.
 *
 * scenes/scene-schema.json and harness/run-schema.json are the one source
 * of the formats' fields, types, ranges, defaults and limits: the Python
 * readers (scenes/schema.py) load them at run time, this program embeds
 * them (CMake generates input-schemas.h from them), and both word their
 * messages alike, so an input is refused by both or by neither.
 */
class InputSchema
{
  public:
    /// The schema of vtopa-scene/1 (fields and size limits).
    static const InputSchema& Scene();
    /// The schema of vtopa-run/1 and its radio object (fields, types, ranges, defaults).
    static const InputSchema& Run();

    /**
     * \brief Refuse an unknown field of \p obj and a missing required one.
     * \param obj a JSON object of kind \p level ("scene", "ues", "spec", "radio", ...)
     * \param where the prefix of the field names in messages, e.g. "radio."
     * \throws FieldError
     */
    void CheckFields(const nlohmann::json& obj, const std::string& level, const std::string& where) const;

    /**
     * \brief CheckFields, then the type and range of every field of \p obj.
     * \throws FieldError
     */
    void CheckObject(const nlohmann::json& obj, const std::string& level, const std::string& where) const;

    /// A field of \p obj, or the schema's default when \p obj does not have it.
    const nlohmann::json& Get(const nlohmann::json& obj, const std::string& level, const std::string& field) const;

    /// A limit of the "limits" object, e.g. "buildings".
    double Limit(const std::string& name) const;

    /// The schema's description of a field ("type", "min", "max", "what", ...).
    const nlohmann::json& Describe(const std::string& level, const std::string& field) const;

    /// A value as JSON text, cut to 60 characters.
    static std::string Snippet(const nlohmann::json& v);
    /// \p text for a one-line message: control characters, line separators,
    /// bidirectional marks and invalid UTF-8 written as escapes (as scenes/schema.py).
    static std::string Printable(const std::string& text);
    /// A value's type in words ("a number", "a list", ...).
    static std::string TypeName(const nlohmann::json& v);

  private:
    explicit InputSchema(const char* text);
    void CheckValue(const nlohmann::json& desc, const nlohmann::json& v, const std::string& field) const;
    void CheckNumber(const nlohmann::json& desc, const nlohmann::json& v, const std::string& field) const;

    nlohmann::json m_doc;
};

} // namespace vtopa
} // namespace ns3

#endif /* VTOPA_INPUT_SCHEMA_H */
