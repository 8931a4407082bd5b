/*
 * SPDX-License-Identifier: GPL-2.0-only
 */
#include "run-spec.h"

#include "input-schema.h"
#include "itu-parameters.h"

#include "ns3/log.h"
#include "ns3/type-id.h"
#include "ns3/wifi-phy-operating-channel.h"
#include "ns3/wifi-remote-station-manager.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <vector>

namespace ns3
{

NS_LOG_COMPONENT_DEFINE("VtopaRunSpec");

namespace vtopa
{

using json = nlohmann::json;

namespace
{

const char* kSceneFormat = "vtopa-scene/1";
const double kTolerance = 1e-6; //!< m: corners and positions that should agree may differ this much

/// ns-3.37's rate controls that abort on HT/VHT rates ("does not support HT rates").
const std::set<std::string> kNonVhtManagers = {
    "ns3::AarfWifiManager",  "ns3::AarfcdWifiManager", "ns3::AmrrWifiManager",
    "ns3::AparfWifiManager", "ns3::ArfWifiManager",    "ns3::CaraWifiManager",
    "ns3::MinstrelWifiManager", "ns3::OnoeWifiManager", "ns3::ParfWifiManager",
    "ns3::RraaWifiManager",  "ns3::RrpaaWifiManager"};

/// A number as a person writes it (no trailing zeros).
std::string
Num(double x)
{
    std::ostringstream os;
    os << x;
    return os.str();
}

std::string
TypeName(const json& v)
{
    return InputSchema::TypeName(v);
}

/// Reads typed fields of one JSON document, failing with "FILE: FIELD: problem".
class Reader
{
  public:
    explicit Reader(std::string file)
        : m_file(std::move(file))
    {
    }

    [[noreturn]] void Fail(const std::string& field, const std::string& problem) const
    {
        throw SpecError(m_file + ": " + field + ": " + problem);
    }

    const json& Require(const json& obj, const std::string& key, const std::string& where) const
    {
        if (!obj.is_object())
        {
            Fail(where, "expected an object, got " + TypeName(obj));
        }
        auto it = obj.find(key);
        if (it == obj.end())
        {
            Fail(Join(where, key), "missing; add this field");
        }
        return *it;
    }

    double Number(const json& v, const std::string& field) const
    {
        if (!v.is_number() || v.is_boolean())
        {
            Fail(field, "expected a number, got " + TypeName(v) + " " + Snippet(v));
        }
        double x = v.get<double>();
        if (!std::isfinite(x))
        {
            Fail(field, "is not a finite number; give a finite value");
        }
        return x;
    }

    std::string String(const json& v, const std::string& field) const
    {
        if (!v.is_string())
        {
            Fail(field, "expected a string, got " + TypeName(v) + " " + Snippet(v));
        }
        return v.get<std::string>();
    }

    Vector Point3(const json& v, const std::string& field) const
    {
        if (!v.is_array() || v.size() != 3)
        {
            Fail(field, "expected a list of 3 numbers [x, y, z], got " + Snippet(v));
        }
        return Vector(Number(v[0], field + "[0]"), Number(v[1], field + "[1]"),
                      Number(v[2], field + "[2]"));
    }

    /// Runs a schema check; its FieldError becomes this file's SpecError.
    template <typename Check>
    void Schema(Check check) const
    {
        try
        {
            check();
        }
        catch (const FieldError& e)
        {
            Fail(e.Field(), e.Problem());
        }
    }

    const std::string& File() const
    {
        return m_file;
    }

    static std::string Join(const std::string& where, const std::string& key)
    {
        return where.empty() ? key : where + "." + key;
    }

    static std::string Snippet(const json& v)
    {
        return InputSchema::Snippet(v);
    }

  private:
    std::string m_file;
};

/// " (field 'k')" for the quoted literal an error message names, if found.
std::string
NearestKey(const std::string& text, const std::string& message)
{
    size_t open = message.find('\'');
    size_t close = message.find('\'', open + 1);
    if (open == std::string::npos || close == std::string::npos)
    {
        return "";
    }
    size_t at = text.find(message.substr(open + 1, close - open - 1));
    if (at == std::string::npos)
    {
        return "";
    }
    size_t colon = text.rfind(':', at);
    size_t keyEnd = colon == std::string::npos ? std::string::npos : text.rfind('"', colon);
    size_t keyStart = keyEnd == std::string::npos || keyEnd == 0 ? std::string::npos : text.rfind('"', keyEnd - 1);
    if (keyStart == std::string::npos)
    {
        return "";
    }
    return " (field '" + text.substr(keyStart + 1, keyEnd - keyStart - 1) + "')";
}

/**
 * The JSON document in \p path (a \p what file): a regular file of at most
 * the schema's file_bytes, nested at most json_nesting levels, each key once
 * per object (as scenes/jsonfile.py reads it).
 */
json
ParseFile(const std::string& path, const std::string& what)
{
    const InputSchema& limits = InputSchema::Scene();
    std::error_code ec;
    const auto status = std::filesystem::status(path, ec);
    if (ec || !std::filesystem::exists(status))
    {
        throw SpecError(path + ": cannot read the " + what + " file: " +
                        (ec ? ec.message() : std::string("No such file or directory")));
    }
    if (std::filesystem::is_directory(status))
    {
        throw SpecError(path + ": is a directory; give the path of a " + what + " file");
    }
    if (!std::filesystem::is_regular_file(status))
    {
        throw SpecError(path + ": is not a regular file (a device or a pipe); give the path of a " +
                        what + " file");
    }
    const auto size = std::filesystem::file_size(path, ec);
    const auto maxBytes = static_cast<std::uintmax_t>(limits.Limit("file_bytes"));
    if (!ec && size > maxBytes)
    {
        throw SpecError(path + ": " + std::to_string(size) + " bytes is larger than the " +
                        std::to_string(maxBytes) + " bytes a " + what +
                        " file may have (docs/limits.md)");
    }
    std::ifstream in(path, std::ios::binary);
    if (!in)
    {
        throw SpecError(path + ": cannot read the " + what + " file: " + std::strerror(errno));
    }
    std::stringstream buffer;
    buffer << in.rdbuf();
    const std::string text = buffer.str();
    const int maxDepth = static_cast<int>(limits.Limit("json_nesting"));
    std::vector<std::set<std::string>> keys; // of the objects being read, innermost last
    auto check = [&](int depth, json::parse_event_t event, json& parsed) {
        if ((event == json::parse_event_t::object_start || event == json::parse_event_t::array_start) &&
            depth >= maxDepth)
        {
            throw SpecError(path + ": nested more than " + std::to_string(maxDepth) +
                            " levels deep; a valid file needs a handful");
        }
        if (event == json::parse_event_t::object_start)
        {
            keys.emplace_back();
        }
        else if (event == json::parse_event_t::object_end && !keys.empty())
        {
            keys.pop_back();
        }
        else if (event == json::parse_event_t::key && !keys.empty() &&
                 !keys.back().insert(parsed.get<std::string>()).second)
        {
            throw SpecError(path + ": " + parsed.get<std::string>().substr(0, 60) +
                            ": duplicated key; name each field once in an object");
        }
        return true;
    };
    try
    {
        return json::parse(text, check);
    }
    catch (const json::exception& e)
    {
        std::string hint;
        if (text.find("NaN") != std::string::npos || text.find("Infinity") != std::string::npos ||
            std::string(e.what()).find("overflow") != std::string::npos)
        {
            hint = " (NaN, Infinity and numbers beyond the double range are not allowed: every "
                   "value must be a finite number)";
        }
        // nlohmann's message quotes what it last read, which may be a huge token.
        std::string what = e.what();
        if (what.size() > 300)
        {
            what = what.substr(0, 297) + "...";
        }
        std::string near = NearestKey(text, what);
        if (near.size() > 80)
        {
            near = near.substr(0, 77) + "...')";
        }
        throw SpecError(path + ": not valid JSON: " + what + near + hint);
    }
}

void
CheckFormat(const Reader& r, const json& doc, const char* expected, const std::string& where)
{
    const json& f = r.Require(doc, "format", where);
    std::string got = r.String(f, Reader::Join(where, "format"));
    if (got != expected)
    {
        r.Fail(Reader::Join(where, "format"),
               "unknown format '" + got + "'; this program reads '" + expected + "'");
    }
}

std::string
Range(const double (&range)[2])
{
    return "[" + Num(range[0]) + ", " + Num(range[1]) + "]";
}

std::string
Describe(const std::string& list, size_t index, const std::string& id)
{
    std::string s = list + "[" + std::to_string(index) + "]";
    return id.empty() ? s : s + " (id '" + id + "')";
}

bool
InVenue(const RunSpec& spec, const Vector& p, double tolerance = 0.0)
{
    return p.x >= spec.venue[0][0] - tolerance && p.x <= spec.venue[0][1] + tolerance &&
           p.y >= spec.venue[1][0] - tolerance && p.y <= spec.venue[1][1] + tolerance &&
           p.z >= spec.venue[2][0] - tolerance && p.z <= spec.venue[2][1] + tolerance;
}

/// Is (p.x, p.y) within kTolerance of an edge of \p b's footprint?
bool
OnWall(const BuildingPrism& b, const Vector& p)
{
    const auto& fp = b.GetFootprint();
    for (size_t i = 0; i < fp.size(); ++i)
    {
        const Vector2D& a = fp[i];
        const Vector2D& c = fp[(i + 1) % fp.size()];
        const double dx = c.x - a.x;
        const double dy = c.y - a.y;
        const double len2 = dx * dx + dy * dy;
        double t = len2 > 0 ? ((p.x - a.x) * dx + (p.y - a.y) * dy) / len2 : 0.0;
        t = std::clamp(t, 0.0, 1.0);
        if (std::hypot(p.x - (a.x + t * dx), p.y - (a.y + t * dy)) <= kTolerance)
        {
            return true;
        }
    }
    return false;
}

/// At most \p limit items (docs/limits.md): time and memory grow with them.
void
CheckCount(const Reader& r, const std::string& field, size_t n, double limit, const std::string& what)
{
    if (n > static_cast<size_t>(limit))
    {
        r.Fail(field, "has " + std::to_string(n) + " " + what + "; at most " +
                          std::to_string(static_cast<size_t>(limit)) +
                          " are supported (docs/limits.md); split or simplify the scene");
    }
}

/// The id of a building or UE: an object with a non-empty string "id".
std::string
EntryId(const Reader& r, const json& entry, const std::string& where)
{
    if (!entry.is_object())
    {
        r.Fail(where, "expected an object, got " + TypeName(entry));
    }
    auto it = entry.find("id");
    if (it == entry.end() || !it->is_string() || it->get<std::string>().empty())
    {
        r.Fail(where, "\"id\" must be a non-empty string, got " +
                          (it == entry.end() ? std::string("none") : Reader::Snippet(*it)));
    }
    return it->get<std::string>();
}


void
ReadScene(const Reader& r, const json& scene, const std::string& where, RunSpec& spec)
{
    const InputSchema& schema = InputSchema::Scene();
    const std::string prefix = where.empty() ? "" : where + ".";
    if (!scene.is_object())
    {
        r.Fail(where.empty() ? "(top level)" : where,
               "expected a JSON object (a vtopa-scene/1 scene), got " + TypeName(scene));
    }
    CheckFormat(r, scene, kSceneFormat, where);
    r.Schema([&] { schema.CheckFields(scene, "scene", prefix); });
    if (scene.contains("name"))
    {
        spec.sceneName = r.String(scene["name"], Reader::Join(where, "name"));
    }
    if (scene.contains("note"))
    {
        r.String(scene["note"], Reader::Join(where, "note"));
    }
    const std::string venueField = Reader::Join(where, "venue");
    const json& venue = r.Require(scene, "venue", where);
    if (!venue.is_object())
    {
        r.Fail(venueField, "expected an object {\"x\": [lo, hi], \"y\": [lo, hi], \"z\": [lo, hi]}, got " +
                               TypeName(venue));
    }
    r.Schema([&] { schema.CheckFields(venue, "venue", venueField + "."); });
    const double maxAbs = schema.Limit("coordinate_abs_m");
    const double maxSpan = schema.Limit("venue_span_m");
    const char* axes[3] = {"x", "y", "z"};
    for (int k = 0; k < 3; ++k)
    {
        std::string field = venueField + "." + axes[k];
        const json& range = r.Require(venue, axes[k], venueField);
        if (!range.is_array() || range.size() != 2)
        {
            r.Fail(field, "expected [min, max], got " + Reader::Snippet(range));
        }
        spec.venue[k][0] = r.Number(range[0], field + "[0]");
        spec.venue[k][1] = r.Number(range[1], field + "[1]");
        if (spec.venue[k][1] <= spec.venue[k][0])
        {
            r.Fail(field, "max must be greater than min");
        }
        if (std::max(std::fabs(spec.venue[k][0]), std::fabs(spec.venue[k][1])) > maxAbs ||
            spec.venue[k][1] - spec.venue[k][0] > maxSpan)
        {
            r.Fail(field, Range(spec.venue[k]) + " is too large: a venue spans at most " + Num(maxSpan) +
                              " m per axis within +-" + Num(maxAbs) + " m (docs/limits.md)");
        }
    }
    if (spec.venue[2][0] > 0)
    {
        r.Fail(venueField + ".z", "lo " + Num(spec.venue[2][0]) + " is above the ground z = 0; start it at 0");
    }
    auto inVenue = [&spec](const Vector& p) { return InVenue(spec, p, kTolerance); };

    const std::string bField = Reader::Join(where, "buildings");
    const json& buildings = r.Require(scene, "buildings", where);
    if (!buildings.is_array())
    {
        r.Fail(bField, "expected a list of buildings, got " + TypeName(buildings));
    }
    CheckCount(r, bField, buildings.size(), schema.Limit("buildings"), "buildings");
    std::map<std::string, size_t> ids; // id -> index
    for (size_t i = 0; i < buildings.size(); ++i)
    {
        const json& b = buildings[i];
        std::string id = EntryId(r, b, Describe(bField, i, ""));
        std::string here = Describe(bField, i, id);
        r.Schema([&] { schema.CheckFields(b, "building", here + "."); });
        if (!ids.emplace(id, i).second)
        {
            r.Fail(here, "duplicates the id of " + bField + "[" + std::to_string(ids[id]) +
                             "]; give each a unique id");
        }
        const json& bottom = r.Require(b, "bottom_corners", here);
        const json& top = r.Require(b, "top_corners", here);
        if (!bottom.is_array())
        {
            r.Fail(here + ".bottom_corners", "expected a list of [x, y, z] corners");
        }
        if (!top.is_array())
        {
            r.Fail(here + ".top_corners", "expected a list of [x, y, z] corners");
        }
        CheckCount(r, here + ".bottom_corners", bottom.size(), schema.Limit("vertices_per_footprint"),
                   "vertices");
        CheckCount(r, here + ".top_corners", top.size(), schema.Limit("vertices_per_footprint"), "vertices");
        std::vector<Vector2D> footprint;
        for (size_t k = 0; k < bottom.size(); ++k)
        {
            std::string f = here + ".bottom_corners[" + std::to_string(k) + "]";
            Vector p = r.Point3(bottom[k], f);
            if (std::fabs(p.z) > 1e-6)
            {
                r.Fail(f, "z is " + Num(p.z) + "; bottom corners lie on the ground (z = 0)");
            }
            footprint.emplace_back(p.x, p.y);
        }
        std::string problem = BuildingPrism::ValidateFootprint(footprint);
        if (!problem.empty())
        {
            r.Fail(here + ".bottom_corners", "the footprint " + problem);
        }
        if (top.size() != bottom.size())
        {
            r.Fail(here + ".top_corners", "has " + std::to_string(top.size()) +
                                              " corners but bottom_corners has " +
                                              std::to_string(bottom.size()) +
                                              "; give one top corner above each bottom corner");
        }
        double height = 0.0;
        for (size_t k = 0; k < top.size(); ++k)
        {
            std::string f = here + ".top_corners[" + std::to_string(k) + "]";
            Vector p = r.Point3(top[k], f);
            if (std::hypot(p.x - footprint[k].x, p.y - footprint[k].y) > 1e-6)
            {
                r.Fail(f, "(x, y) differs from bottom_corners[" + std::to_string(k) +
                              "]; top corners must lie above the bottom corners, in the same order");
            }
            if (k == 0)
            {
                height = p.z;
            }
            else if (std::fabs(p.z - height) > 1e-6)
            {
                r.Fail(f, "z " + Num(p.z) + " differs from the roof height " +
                              Num(height) + " of top_corners[0]; roofs are flat: give all top corners the same z");
            }
        }
        if (height <= 0)
        {
            r.Fail(here + ".top_corners", "the roof height is " + Num(height) +
                                              "; a building needs a height > 0");
        }
        for (const auto& p : footprint)
        {
            if (!inVenue(Vector(p.x, p.y, 0)) || height > spec.venue[2][1] + kTolerance)
            {
                r.Fail(here, "lies (partly) outside the venue; move it inside or enlarge the venue");
            }
        }
        spec.buildings.emplace_back(id, footprint, height);
    }

    const std::string uField = Reader::Join(where, "ues");
    const json& ues = r.Require(scene, "ues", where);
    if (!ues.is_array() || ues.empty())
    {
        r.Fail(uField, "expected a non-empty list of UEs, got " + Reader::Snippet(ues));
    }
    CheckCount(r, uField, ues.size(), schema.Limit("ues"), "UEs");
    std::map<std::string, size_t> ueIds; // id -> index
    for (size_t i = 0; i < ues.size(); ++i)
    {
        const json& u = ues[i];
        std::string id = EntryId(r, u, Describe(uField, i, ""));
        std::string here = Describe(uField, i, id);
        r.Schema([&] { schema.CheckFields(u, "ue", here + "."); });
        if (!ueIds.emplace(id, i).second)
        {
            r.Fail(here, "duplicates the id of " + uField + "[" + std::to_string(ueIds[id]) +
                             "]; give each a unique id");
        }
        Vector p = r.Point3(r.Require(u, "position", here), here + ".position");
        if (p.z <= 0)
        {
            r.Fail(here + ".position[2]", "z " + Num(p.z) + " is not above the ground; give the antenna "
                                                              "height, e.g. 1.5 (the ITU-R P.1411 models need z > 0)");
        }
        if (!inVenue(p))
        {
            r.Fail(here + ".position", "UE '" + id + "' lies outside the venue");
        }
        for (const auto& b : spec.buildings)
        {
            if (p.z <= b.GetHeight() + kTolerance)
            {
                const bool wall = OnWall(b, p);
                if (wall || b.FootprintContains(p.x, p.y))
                {
                    r.Fail(here + ".position", "UE '" + id + "' is " + (wall ? "on the wall of" : "inside") +
                                                  " building '" + b.GetId() +
                                                  "'; move it outside the footprint or above the roof");
                }
            }
        }
        spec.ues.push_back(UeSpec{id, p, 0.0});
    }
}

/// The centre (MHz) of 5 GHz OFDM channel \p number of \p widthMhz in ns-3's table, or 0.
uint16_t
ChannelCentreMhz(int64_t number, int64_t widthMhz)
{
    for (const auto& [n, mhz, width, type, band] : WifiPhyOperatingChannel::m_frequencyChannels)
    {
        if (n == number && width == widthMhz && type == WIFI_PHY_OFDM_CHANNEL &&
            band == WIFI_PHY_BAND_5GHZ)
        {
            return mhz;
        }
    }
    return 0;
}

/// "42, 58, ..." : the 5 GHz channel numbers ns-3 knows for a width.
std::string
ChannelList(int64_t widthMhz)
{
    std::string list;
    for (const auto& [n, mhz, width, type, band] : WifiPhyOperatingChannel::m_frequencyChannels)
    {
        if (width == widthMhz && type == WIFI_PHY_OFDM_CHANNEL && band == WIFI_PHY_BAND_5GHZ)
        {
            list += (list.empty() ? "" : ", ") + std::to_string(n);
        }
    }
    return list;
}

/// A rate control that exists and can drive 802.11ac (else ns-3 crashes or aborts).
void
CheckStationManager(const Reader& r, const std::string& name, const std::string& f)
{
    TypeId tid;
    if (!TypeId::LookupByNameFailSafe(name, &tid))
    {
        r.Fail(f, "no ns-3 type '" + name + "'; give a rate control such as "
                  "ns3::IdealWifiManager, ns3::MinstrelHtWifiManager or ns3::ConstantRateWifiManager");
    }
    if (tid == WifiRemoteStationManager::GetTypeId() ||
        !tid.IsChildOf(WifiRemoteStationManager::GetTypeId()) || !tid.HasConstructor())
    {
        r.Fail(f, "'" + name + "' is not a WifiRemoteStationManager; give e.g. ns3::IdealWifiManager");
    }
    if (kNonVhtManagers.count(name))
    {
        r.Fail(f, "'" + name + "' does not support 802.11ac (VHT) rates in ns-3; give "
                  "ns3::IdealWifiManager, ns3::MinstrelHtWifiManager, "
                  "ns3::ThompsonSamplingWifiManager or ns3::ConstantRateWifiManager");
    }
}

/// The channel (number, width) must be one ns-3 knows; the propagation follows its centre.
void
ResolveChannel(const Reader& r, const json& radio, RadioSpec& o)
{
    o.centreFrequencyMhz = ChannelCentreMhz(o.channelNumber, o.channelWidthMhz);
    if (o.centreFrequencyMhz == 0)
    {
        std::string field = radio.contains("channel_number") ? "radio.channel_number"
                                                             : "radio.channel_width_mhz";
        r.Fail(field, "channel " + std::to_string(o.channelNumber) + " is not a 5 GHz " +
                          std::to_string(o.channelWidthMhz) + " MHz channel; give radio.channel_number "
                          "one of: " + ChannelList(o.channelWidthMhz));
    }
    if (o.frequencyHz && std::fabs(*o.frequencyHz - o.centreFrequencyMhz * 1e6) > 0.5)
    {
        r.Fail("radio.frequency_hz",
               Num(*o.frequencyHz) + " Hz is not the centre of channel " +
                   std::to_string(o.channelNumber) + " (" + std::to_string(o.centreFrequencyMhz) +
                   " MHz): the propagation frequency follows the channel; drop this field or set "
                   "radio.channel_number");
    }
}

/// Every radio parameter: the spec's value (checked against the schema) or the schema's default.
void
ReadRadio(const Reader& r, const json& radio, RunSpec& spec, bool resolveChannel)
{
    const InputSchema& schema = InputSchema::Run();
    auto get = [&](const std::string& key) -> const json& { return schema.Get(radio, "radio", key); };
    auto optional = [&](const std::string& key) -> std::optional<double> {
        return radio.contains(key) ? std::optional<double>(radio[key].get<double>()) : std::nullopt;
    };
    RadioSpec& o = spec.radio;
    o.channelNumber = get("channel_number").get<uint16_t>();
    o.channelWidthMhz = get("channel_width_mhz").get<uint16_t>();
    o.guardIntervalNs = get("guard_interval_ns").get<uint16_t>();
    o.txPowerDbm = get("tx_power_dbm").get<double>();
    o.txGainDbi = get("tx_gain_dbi").get<double>();
    o.rxGainDbi = get("rx_gain_dbi").get<double>();
    o.rxNoiseFigureDb = get("rx_noise_figure_db").get<double>();
    o.packetSizeBytes = get("packet_size_bytes").get<uint32_t>();
    o.stationManager = get("station_manager").get<std::string>();
    o.frequencyHz = optional("frequency_hz");
    o.rooftopLevelM = optional("rooftop_level_m");
    o.streetWidthM = optional("street_width_m");
    o.buildingSeparationM = optional("building_separation_m");
    o.streetOrientationDeg = optional("street_orientation_deg");
    o.buildingsExtendM = optional("buildings_extend_m");
    o.environment = get("environment").get<std::string>();
    o.citySize = get("city_size").get<std::string>();
    o.tcQueueMaxPackets = get("tc_queue_max_packets").get<uint32_t>();
    o.macQueueMaxPackets = get("mac_queue_max_packets").get<uint32_t>();
    o.macQueueMaxDelayMs = get("mac_queue_max_delay_ms").get<double>();
    // The schema allows only VHT-capable managers; check the type with ns-3 all the same.
    CheckStationManager(r, o.stationManager, "radio.station_manager");
    if (resolveChannel)
    {
        ResolveChannel(r, radio, o);
    }
}

} // namespace

namespace
{

/// The street width derived from the scene (when the spec sets none) must lie in
/// the range ns-3's ITU-R P.1411 model accepts, else setting it aborts the run.
void
CheckDerivedStreetWidth(const Reader& r, const RunSpec& spec, const InputSchema& schema)
{
    if (spec.radio.streetWidthM || spec.buildings.size() < 2)
    {
        return;
    }
    const double hi = schema.Describe("radio", "street_width_m").at("max").get<double>();
    const double derived = DeriveItuParameters(spec.buildings).streetWidthM;
    if (derived > hi)
    {
        r.Fail("radio.street_width_m",
               "not set, and the scene's buildings give " + Num(derived) +
                   " m (the mean gap from each building to the nearest other one), beyond the " +
                   Num(hi) + " m of ns-3's ITU-R P.1411 model; set radio.street_width_m");
    }
}

/// Bounded time and memory (docs/limits.md): the packets a run offers, and the
/// bytes its sending UEs' queues can hold when saturated (as harness/runspec.py).
void
CheckLoad(const Reader& r, const RunSpec& spec, const InputSchema& schema)
{
    const double size = spec.radio.packetSizeBytes;
    double rate = 0.0;
    double sending = 0.0;
    for (const auto& ue : spec.ues)
    {
        rate += ue.demandMbps * 1e6 / (8.0 * size);
        sending += ue.demandMbps > 0 ? 1.0 : 0.0;
    }
    const double maxPackets = schema.Limit("packets_per_run");
    if (rate * spec.durationS > maxPackets)
    {
        r.Fail("duration_s", Num(spec.durationS) + " s at " + Num(rate) +
                                 " packets per second (all UEs) is more than " + Num(maxPackets) +
                                 " packets in a run; shorten the run, lower the demands or raise "
                                 "radio.packet_size_bytes (docs/limits.md)");
    }
    const double held =
        (double(spec.radio.tcQueueMaxPackets) + spec.radio.macQueueMaxPackets) * size * sending;
    const double maxHeld = schema.Limit("queued_bytes_per_run");
    if (held > maxHeld)
    {
        r.Fail("radio.tc_queue_max_packets",
               "the sending UEs' queues can hold " + Num(held) +
                   " bytes ((tc_queue_max_packets + mac_queue_max_packets) x packet_size_bytes x "
                   "sending UEs), more than " + Num(maxHeld) +
                   "; lower the queue sizes or the packet size (docs/limits.md)");
    }
}

/// "50, 114": channel numbers for a message.
std::string
Numbers(const std::vector<uint16_t>& channels)
{
    std::string list;
    for (uint16_t c : channels)
    {
        list += (list.empty() ? "" : ", ") + std::to_string(c);
    }
    return list;
}

/// A UAV's position: above the ground, inside the venue, outside every building.
Vector
ReadUavPosition(const Reader& r, const json& v, const std::string& field, const RunSpec& spec)
{
    Vector p = r.Point3(v, field);
    if (p.z <= 0)
    {
        r.Fail(field + "[2]", "the UAV's height must be > 0");
    }
    if (!InVenue(spec, p))
    {
        r.Fail(field, "the UAV lies outside the scene's venue (x " + Range(spec.venue[0]) + ", y " +
                          Range(spec.venue[1]) + ", z " + Range(spec.venue[2]) + "); move it inside");
    }
    for (const auto& b : spec.buildings)
    {
        if (b.IsInside(p))
        {
            r.Fail(field, "the UAV is inside building '" + b.GetId() + "'; move it outside or above the roof");
        }
    }
    return p;
}

/// The channel of each UAV of "uavs" (docs/simulator.md): its own, or the default.
void
ReadUavChannels(const Reader& r, const json& uavs, const json& radio, RunSpec& spec)
{
    const size_t k = uavs.size();
    const uint16_t width = spec.radio.channelWidthMhz;
    const std::vector<uint16_t>& plan = NonOverlappingChannels(width);
    if (k > 1 && radio.contains("channel_number"))
    {
        r.Fail("radio.channel_number", "with " + std::to_string(k) +
                                           " UAVs each has its own channel: give uavs[k].channel "
                                           "instead and drop radio.channel_number");
    }
    if (k > 1 && radio.contains("frequency_hz"))
    {
        r.Fail("radio.frequency_hz", "with " + std::to_string(k) +
                                         " UAVs the propagation frequency follows each UAV's channel; "
                                         "drop this field");
    }
    if (k > plan.size() && !spec.coChannel)
    {
        uint16_t narrower = 0;
        for (uint16_t w : {80, 40, 20})
        {
            if (w < width && NonOverlappingChannels(w).size() >= k && narrower == 0)
            {
                narrower = w;
            }
        }
        const std::string fix =
            narrower ? "a narrower radio.channel_width_mhz (" + std::to_string(narrower) + ": " +
                           std::to_string(NonOverlappingChannels(narrower).size()) + " channels), "
                     : std::string();
        r.Fail("uavs", "has " + std::to_string(k) + " UAVs; at " + std::to_string(width) +
                           " MHz there are only " + std::to_string(plan.size()) +
                           " non-overlapping 5 GHz channels (" + Numbers(plan) +
                           "), one per UAV; use " + fix +
                           "fewer UAVs, or co_channel true to let UAVs share channels");
    }
    std::map<uint16_t, size_t> used; // channel -> the first UAV on it
    for (size_t i = 0; i < k; ++i)
    {
        const std::string f = "uavs[" + std::to_string(i) + "].channel";
        UavSpec& uav = spec.uavs[i];
        if (uavs[i].contains("channel"))
        {
            uav.channelNumber = uavs[i]["channel"].get<uint16_t>();
            if (k == 1 && radio.contains("channel_number") &&
                uav.channelNumber != spec.radio.channelNumber)
            {
                r.Fail(f, "channel " + std::to_string(uav.channelNumber) +
                              " differs from radio.channel_number " +
                              std::to_string(spec.radio.channelNumber) + "; give one of them");
            }
        }
        else
        {
            uav.channelNumber = k == 1 ? spec.radio.channelNumber : plan[i % plan.size()];
        }
        uav.centreFrequencyMhz = ChannelCentreMhz(uav.channelNumber, width);
        if (uav.centreFrequencyMhz == 0)
        {
            r.Fail(f, "channel " + std::to_string(uav.channelNumber) + " is not a 5 GHz " +
                          std::to_string(width) + " MHz channel (radio.channel_width_mhz); give one of: " +
                          Numbers(plan) + " (non-overlapping), or another of ns-3's: " + ChannelList(width));
        }
        auto [it, fresh] = used.emplace(uav.channelNumber, i);
        if (!fresh && !spec.coChannel)
        {
            r.Fail(f, "channel " + std::to_string(uav.channelNumber) + " is also uavs[" +
                          std::to_string(it->second) + "]'s; give each UAV its own channel (at " +
                          std::to_string(width) + " MHz: " + Numbers(plan) +
                          "), or set co_channel true to simulate co-channel interference");
        }
    }
    spec.radio.channelNumber = spec.uavs[0].channelNumber;
    spec.radio.centreFrequencyMhz = spec.uavs[0].centreFrequencyMhz;
}

/// Each UE's UAV for association "assigned": the one whose uavs[k].ues names it.
void
ReadAssignment(const Reader& r, const json& uavs, RunSpec& spec)
{
    bool anyList = false;
    std::map<std::string, size_t> owner;
    for (size_t i = 0; i < uavs.size(); ++i)
    {
        if (!uavs[i].contains("ues"))
        {
            continue;
        }
        anyList = true;
        const json& ues = uavs[i]["ues"];
        for (size_t j = 0; j < ues.size(); ++j)
        {
            const std::string id = ues[j].get<std::string>();
            const std::string f = "uavs[" + std::to_string(i) + "].ues[" + std::to_string(j) + "]";
            auto ue = std::find_if(spec.ues.begin(), spec.ues.end(),
                                   [&id](const UeSpec& u) { return u.id == id; });
            if (ue == spec.ues.end())
            {
                r.Fail(f, "unknown UE '" + id.substr(0, 60) + "'; name a UE of the scene");
            }
            auto [it, fresh] = owner.emplace(id, i);
            if (!fresh)
            {
                r.Fail(f, "UE '" + id.substr(0, 60) + "' is also listed by uavs[" +
                              std::to_string(it->second) + "]; give each UE one UAV");
            }
            ue->uav = static_cast<int>(i);
        }
    }
    if (!anyList && uavs.size() == 1)
    {
        for (auto& ue : spec.ues)
        {
            ue.uav = 0;
        }
        return;
    }
    for (const auto& ue : spec.ues)
    {
        if (ue.demandMbps > 0 && ue.uav < 0)
        {
            r.Fail("uavs", "UE '" + ue.id.substr(0, 60) +
                               "' sends (demands_mbps) but no uavs[k].ues lists it; add it to its "
                               "UAV's list, or set association \"strongest\"");
        }
    }
}

/// The UAVs ("uav", or "uavs" with their channels) and each UE's association.
void
ReadUavs(const Reader& r, const json& doc, const json& radio, RunSpec& spec)
{
    const InputSchema& schema = InputSchema::Run();
    spec.association = schema.Get(doc, "spec", "association").get<std::string>();
    spec.coChannel = schema.Get(doc, "spec", "co_channel").get<bool>();
    if (doc.contains("uav"))
    {
        spec.multiUav = false;
        spec.uavs = {UavSpec{spec.uav, spec.radio.channelNumber, spec.radio.centreFrequencyMhz}};
        for (auto& ue : spec.ues)
        {
            ue.uav = 0;
        }
        return;
    }
    spec.multiUav = true;
    const json& uavs = doc["uavs"];
    for (size_t i = 0; i < uavs.size(); ++i)
    {
        const std::string f = "uavs[" + std::to_string(i) + "].position";
        spec.uavs.push_back(UavSpec{ReadUavPosition(r, uavs[i]["position"], f, spec), 0, 0});
        if (spec.association == "strongest" && uavs[i].contains("ues"))
        {
            r.Fail("uavs[" + std::to_string(i) + "].ues",
                   "given with association \"strongest\", which picks each UE's UAV itself; drop the "
                   "lists or set association \"assigned\"");
        }
    }
    spec.uav = spec.uavs[0].position;
    ReadUavChannels(r, uavs, radio, spec);
    if (radio.contains("frequency_hz") &&
        std::fabs(radio["frequency_hz"].get<double>() - spec.radio.centreFrequencyMhz * 1e6) > 0.5)
    {
        r.Fail("radio.frequency_hz", Num(radio["frequency_hz"].get<double>()) +
                                         " Hz is not the centre of the UAV's channel " +
                                         std::to_string(spec.radio.channelNumber) +
                                         "; drop this field");
    }
    if (spec.association == "assigned")
    {
        ReadAssignment(r, uavs, spec);
    }
}

} // namespace

const std::vector<uint16_t>&
NonOverlappingChannels(uint16_t widthMhz)
{
    static const std::map<uint16_t, std::vector<uint16_t>> kChannels = {
        {20, {36, 40, 44, 48, 52, 56, 60, 64, 100, 104, 108, 112, 116, 120, 124, 128, 132, 136,
              140, 144, 149, 153, 157, 161, 165}},
        {40, {38, 46, 54, 62, 102, 110, 118, 126, 134, 142, 151, 159}},
        {80, {42, 58, 106, 122, 138, 155}},
        {160, {50, 114}},
    };
    static const std::vector<uint16_t> kNone;
    auto it = kChannels.find(widthMhz);
    return it == kChannels.end() ? kNone : it->second;
}

RunSpec
LoadRunSpec(const std::string& path)
{
    const InputSchema& schema = InputSchema::Run();
    RunSpec spec;
    spec.specPath = path;
    Reader r(path);
    json doc = ParseFile(path, "run spec");
    if (!doc.is_object())
    {
        r.Fail("(top level)", "expected a JSON object, got " + TypeName(doc));
    }
    // Every field known, every required one present, each of its type and range.
    r.Schema([&] { schema.CheckObject(doc, "spec", ""); });

    const json& scene = doc["scene"];
    if (scene.is_string())
    {
        std::filesystem::path p(scene.get<std::string>());
        if (p.is_relative())
        {
            p = std::filesystem::absolute(path).parent_path() / p;
        }
        spec.sceneSource = p.lexically_normal().string();
        json sceneDoc = ParseFile(spec.sceneSource, "scene");
        ReadScene(Reader(spec.sceneSource), sceneDoc, "", spec);
    }
    else
    {
        spec.sceneSource = "<inline>";
        ReadScene(r, scene, "scene", spec);
    }

    const json& radio = doc.contains("radio") ? doc["radio"] : json::object();
    if (doc.contains("uav"))
    {
        spec.uav = ReadUavPosition(r, doc["uav"], "uav", spec);
    }
    // With "uavs", radio.channel_number is the channel of a lone UAV that names none.
    ReadRadio(r, radio, spec,
              !doc.contains("uavs") || (doc["uavs"].size() == 1 && !doc["uavs"][0].contains("channel")));
    CheckDerivedStreetWidth(r, spec, schema);

    const double maxRate = schema.Limit("packets_per_second_per_ue");
    const json& demands = doc["demands_mbps"];
    for (auto it = demands.begin(); it != demands.end(); ++it)
    {
        const std::string f = "demands_mbps." + it.key().substr(0, 60);
        auto ue = std::find_if(spec.ues.begin(), spec.ues.end(),
                               [&it](const UeSpec& u) { return u.id == it.key(); });
        if (ue == spec.ues.end())
        {
            std::string list;
            for (size_t i = 0; i < spec.ues.size() && i < 20; ++i)
            {
                list += (list.empty() ? "" : ", ") + spec.ues[i].id;
            }
            r.Fail(f, "unknown UE '" + it.key().substr(0, 60) + "'; the scene's UEs are: " + list);
        }
        const double d = it.value().get<double>();
        if (d * 1e6 / (8.0 * spec.radio.packetSizeBytes) > maxRate)
        {
            r.Fail(f, Num(d) + " Mbit/s in packets of " + std::to_string(spec.radio.packetSizeBytes) +
                          " bytes is more than " + Num(maxRate) +
                          " packets per second; lower the demand or raise radio.packet_size_bytes "
                          "(docs/limits.md)");
        }
        ue->demandMbps = d;
    }

    spec.run = schema.Get(doc, "spec", "run").get<uint32_t>();
    spec.seed = schema.Get(doc, "spec", "seed").get<uint32_t>();
    spec.durationS = schema.Get(doc, "spec", "duration_s").get<double>();
    spec.warmupS = schema.Get(doc, "spec", "warmup_s").get<double>();
    if (spec.durationS <= spec.warmupS)
    {
        r.Fail("duration_s", "must be greater than warmup_s (" + Num(spec.warmupS) +
                                 "): it is the total simulated time, warm-up included");
    }
    ReadUavs(r, doc, radio, spec);
    CheckLoad(r, spec, schema);
    NS_LOG_INFO("read " << path << ": " << spec.uavs.size() << " UAV(s), association "
                        << spec.association << (spec.coChannel ? ", co-channel allowed" : ""));
    NS_LOG_INFO("read " << path << ": " << spec.buildings.size() << " buildings, " << spec.ues.size()
                        << " UEs");
    return spec;
}

} // namespace vtopa
} // namespace ns3
