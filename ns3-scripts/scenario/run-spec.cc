/*
 * SPDX-License-Identifier: GPL-2.0-only
 */
#include "run-spec.h"

#include "ns3/type-id.h"
#include "ns3/wifi-phy-operating-channel.h"
#include "ns3/wifi-remote-station-manager.h"

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <algorithm>
#include <set>
#include <sstream>

namespace ns3
{
namespace vtopa
{

using json = nlohmann::json;

namespace
{

const char* kRunFormat = "vtopa-run/1";
const char* kSceneFormat = "vtopa-scene/1";
const int64_t kMaxQueuePackets = 1000000; //!< far above any useful queue; keeps memory bounded
const double kMaxQueueDelayMs = 3.6e6;    //!< one hour, the longest run
const double kMaxDurationS = 3600.0;      //!< a run of at most one hour of simulated time
const double kMaxDemandMbps = 10000.0;    //!< well above any 802.11ac link
const double kMinDemandMbps = 1e-3;       //!< 1 kbit/s: below it a run sends (almost) nothing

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

    int64_t Integer(const json& v, const std::string& field) const
    {
        double x = Number(v, field);
        if (std::floor(x) != x)
        {
            Fail(field, "expected an integer, got " + Snippet(v));
        }
        // Read integers as integers and range-check doubles before the cast:
        // a huge value must fail, not wrap around.
        if (v.is_number_unsigned() && v.get<uint64_t>() > uint64_t(std::numeric_limits<int64_t>::max()))
        {
            Fail(field, "the integer " + Snippet(v) + " is out of range");
        }
        if (v.is_number_integer())
        {
            return v.get<int64_t>();
        }
        if (std::fabs(x) > 9007199254740992.0) // 2^53: beyond it doubles skip integers
        {
            Fail(field, "the integer " + Snippet(v) + " is out of range");
        }
        return static_cast<int64_t>(x);
    }

    /// An integer in [lo, hi]; the message says which range and why.
    int64_t IntegerIn(const json& v,
                      const std::string& field,
                      int64_t lo,
                      int64_t hi,
                      const std::string& what) const
    {
        int64_t n = Integer(v, field);
        if (n < lo || n > hi)
        {
            Fail(field, "is " + Snippet(v) + "; " + what + " must be an integer in [" +
                            std::to_string(lo) + ", " + std::to_string(hi) + "]");
        }
        return n;
    }

    /// A finite number in [lo, hi]; the message says which range and why.
    double NumberIn(const json& v,
                    const std::string& field,
                    double lo,
                    double hi,
                    const std::string& what) const
    {
        double x = Number(v, field);
        if (x < lo || x > hi)
        {
            Fail(field, "is " + Snippet(v) + "; " + what + " must be in [" + NumText(lo) + ", " +
                            NumText(hi) + "]");
        }
        return x;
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

    const std::string& File() const
    {
        return m_file;
    }

    static std::string Join(const std::string& where, const std::string& key)
    {
        return where.empty() ? key : where + "." + key;
    }

    static std::string NumText(double x)
    {
        std::ostringstream os;
        os << x;
        return os.str();
    }

    static std::string Snippet(const json& v)
    {
        std::string s = v.dump();
        return s.size() > 60 ? s.substr(0, 57) + "..." : s;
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

json
ParseFile(const std::string& path, const std::string& what)
{
    std::ifstream in(path);
    if (!in)
    {
        throw SpecError(path + ": cannot open the " + what + " file (does it exist and is it readable?)");
    }
    std::stringstream buffer;
    buffer << in.rdbuf();
    try
    {
        return json::parse(buffer.str());
    }
    catch (const json::exception& e)
    {
        std::string hint;
        const std::string& text = buffer.str();
        if (text.find("NaN") != std::string::npos || text.find("Infinity") != std::string::npos ||
            std::string(e.what()).find("overflow") != std::string::npos)
        {
            hint = " (NaN, Infinity and numbers beyond the double range are not allowed: every "
                   "value must be a finite number)";
        }
        throw SpecError(path + ": not valid JSON: " + e.what() + NearestKey(text, e.what()) + hint);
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

bool
InVenue(const RunSpec& spec, const Vector& p)
{
    return p.x >= spec.venue[0][0] && p.x <= spec.venue[0][1] && p.y >= spec.venue[1][0] &&
           p.y <= spec.venue[1][1] && p.z >= spec.venue[2][0] && p.z <= spec.venue[2][1];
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

void
ReadScene(const Reader& r, const json& scene, const std::string& where, RunSpec& spec)
{
    CheckFormat(r, scene, kSceneFormat, where);
    if (scene.contains("name"))
    {
        spec.sceneName = r.String(scene["name"], Reader::Join(where, "name"));
    }
    const std::string venueField = Reader::Join(where, "venue");
    const json& venue = r.Require(scene, "venue", where);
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
    }
    auto inVenue = [&spec](const Vector& p) { return InVenue(spec, p); };

    const std::string bField = Reader::Join(where, "buildings");
    const json& buildings = r.Require(scene, "buildings", where);
    if (!buildings.is_array())
    {
        r.Fail(bField, "expected a list of buildings, got " + TypeName(buildings));
    }
    std::set<std::string> ids;
    for (size_t i = 0; i < buildings.size(); ++i)
    {
        const json& b = buildings[i];
        std::string id;
        if (b.is_object() && b.contains("id"))
        {
            id = r.String(b["id"], Describe(bField, i, "") + ".id");
        }
        std::string here = Describe(bField, i, id);
        r.Require(b, "id", Describe(bField, i, ""));
        if (!ids.insert(id).second)
        {
            r.Fail(here + ".id", "duplicated id '" + id + "'; give every building its own id");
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
            if (!inVenue(Vector(p.x, p.y, 0)) || height > spec.venue[2][1])
            {
                r.Fail(here, "lies (partly) outside the venue; move it inside or enlarge the venue");
            }
        }
        spec.buildings.emplace_back(id, footprint, height);
    }

    const std::string uField = Reader::Join(where, "ues");
    const json& ues = r.Require(scene, "ues", where);
    if (!ues.is_array())
    {
        r.Fail(uField, "expected a list of UEs, got " + TypeName(ues));
    }
    std::set<std::string> ueIds;
    for (size_t i = 0; i < ues.size(); ++i)
    {
        const json& u = ues[i];
        r.Require(u, "id", Describe(uField, i, ""));
        std::string id = r.String(u["id"], Describe(uField, i, "") + ".id");
        std::string here = Describe(uField, i, id);
        if (!ueIds.insert(id).second)
        {
            r.Fail(here + ".id", "duplicated id '" + id + "'; give every UE its own id");
        }
        Vector p = r.Point3(r.Require(u, "position", here), here + ".position");
        if (p.z <= 0)
        {
            r.Fail(here + ".position[2]", "UE '" + id + "' has antenna height " + Num(p.z) +
                                              "; the ITU-R P.1411 models need z > 0 (e.g. 1.5)");
        }
        if (!inVenue(p))
        {
            r.Fail(here + ".position", "UE '" + id + "' lies outside the venue");
        }
        for (const auto& b : spec.buildings)
        {
            if (b.IsInside(p))
            {
                r.Fail(here + ".position", "UE '" + id + "' is inside building '" + b.GetId() +
                                              "'; move it outside the footprint or above the roof");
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

/// A finite number > 0 and at most \p hi.
double
Positive(const Reader& r, const json& v, const std::string& f, double hi, const std::string& what)
{
    double x = r.Number(v, f);
    if (x <= 0 || x > hi)
    {
        r.Fail(f, "is " + Num(x) + "; " + what + " must be > 0 and at most " + Num(hi));
    }
    return x;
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

void
ReadRadio(const Reader& r, const json& radio, RunSpec& spec)
{
    if (!radio.is_object())
    {
        r.Fail("radio", "expected an object of overrides, got " + TypeName(radio));
    }
    RadioSpec& o = spec.radio;
    static const std::set<std::string> known = {
        "channel_number", "channel_width_mhz", "guard_interval_ns", "tx_power_dbm", "tx_gain_dbi",
        "rx_gain_dbi", "rx_noise_figure_db", "packet_size_bytes", "station_manager", "frequency_hz",
        "rooftop_level_m", "street_width_m", "building_separation_m", "street_orientation_deg",
        "buildings_extend_m", "environment", "city_size", "tc_queue_max_packets",
        "mac_queue_max_packets", "mac_queue_max_delay_ms"};
    for (auto it = radio.begin(); it != radio.end(); ++it)
    {
        const std::string key = it.key();
        const std::string f = "radio." + key;
        const json& v = it.value();
        if (!known.count(key))
        {
            std::string list;
            for (const auto& k : known)
            {
                list += (list.empty() ? "" : ", ") + k;
            }
            r.Fail(f, "unknown radio parameter; known ones: " + list);
        }
        if (key == "channel_number")
        {
            o.channelNumber = static_cast<uint16_t>(r.IntegerIn(v, f, 1, 255, "a channel number"));
        }
        else if (key == "channel_width_mhz")
        {
            int64_t w = r.Integer(v, f);
            if (w != 20 && w != 40 && w != 80 && w != 160)
            {
                r.Fail(f, "802.11ac channels are 20, 40, 80 or 160 MHz wide");
            }
            o.channelWidthMhz = static_cast<uint16_t>(w);
        }
        else if (key == "guard_interval_ns")
        {
            int64_t gi = r.Integer(v, f);
            if (gi != 800 && gi != 400)
            {
                r.Fail(f, "802.11ac guard intervals are 800 or 400 ns");
            }
            o.guardIntervalNs = static_cast<uint16_t>(gi);
        }
        else if (key == "tx_power_dbm")
        {
            o.txPowerDbm = r.NumberIn(v, f, -50, 50, "the transmit power (dBm)");
        }
        else if (key == "tx_gain_dbi")
        {
            o.txGainDbi = r.NumberIn(v, f, -50, 50, "the antenna gain (dBi)");
        }
        else if (key == "rx_gain_dbi")
        {
            o.rxGainDbi = r.NumberIn(v, f, -50, 50, "the antenna gain (dBi)");
        }
        else if (key == "rx_noise_figure_db")
        {
            o.rxNoiseFigureDb = r.NumberIn(v, f, 0, 50, "the noise figure (dB)");
        }
        else if (key == "packet_size_bytes")
        {
            o.packetSizeBytes = static_cast<uint32_t>(
                r.IntegerIn(v, f, 12, 65000, "the UDP payload (bytes, SeqTsHeader included)"));
        }
        else if (key == "station_manager")
        {
            o.stationManager = r.String(v, f);
            CheckStationManager(r, o.stationManager, f);
        }
        else if (key == "environment")
        {
            o.environment = r.String(v, f);
            if (o.environment != "Urban" && o.environment != "SubUrban" && o.environment != "OpenAreas")
            {
                r.Fail(f, "must be Urban, SubUrban or OpenAreas");
            }
        }
        else if (key == "city_size")
        {
            o.citySize = r.String(v, f);
            if (o.citySize != "Small" && o.citySize != "Medium" && o.citySize != "Large")
            {
                r.Fail(f, "must be Small, Medium or Large");
            }
        }
        else if (key == "tc_queue_max_packets")
        {
            o.tcQueueMaxPackets = static_cast<uint32_t>(
                r.IntegerIn(v, f, 1, kMaxQueuePackets,
                            "the queue disc's size in packets (ns-3's default 10240)"));
        }
        else if (key == "mac_queue_max_packets")
        {
            o.macQueueMaxPackets = static_cast<uint32_t>(
                r.IntegerIn(v, f, 1, kMaxQueuePackets,
                            "the Wi-Fi MAC queue's size in packets (ns-3's default 500)"));
        }
        else if (key == "mac_queue_max_delay_ms")
        {
            o.macQueueMaxDelayMs = Positive(r, v, f, kMaxQueueDelayMs,
                                            "the Wi-Fi MAC queue's MaxDelay in ms (ns-3's default 500)");
        }
        else if (key == "frequency_hz")
        {
            o.frequencyHz = Positive(r, v, f, 1e11, "the frequency (Hz)"); // checked against the channel below
        }
        else if (key == "rooftop_level_m")
        {
            // ns-3's ItuR1411NlosOverRooftop accepts rooftop levels up to 90 m.
            o.rooftopLevelM = Positive(r, v, f, 90, "the rooftop level (m) of ns-3's ITU-R P.1411 model");
        }
        else if (key == "street_width_m")
        {
            o.streetWidthM = Positive(r, v, f, 10000, "the street width (m)");
        }
        else if (key == "building_separation_m")
        {
            o.buildingSeparationM = Positive(r, v, f, 10000, "the building separation (m)");
        }
        else if (key == "street_orientation_deg")
        {
            o.streetOrientationDeg = r.NumberIn(v, f, 0, 90, "the street orientation (degrees)");
        }
        else if (key == "buildings_extend_m")
        {
            o.buildingsExtendM = Positive(r, v, f, 10000, "the buildings' extent (m)");
        }
    }
    ResolveChannel(r, radio, o);
}

} // namespace

RunSpec
LoadRunSpec(const std::string& path)
{
    RunSpec spec;
    spec.specPath = path;
    Reader r(path);
    json doc = ParseFile(path, "run spec");
    if (!doc.is_object())
    {
        r.Fail("(top level)", "expected a JSON object, got " + TypeName(doc));
    }
    static const std::set<std::string> known = {"format", "scene", "uav", "demands_mbps", "run",
                                                "seed", "duration_s", "warmup_s", "radio",
                                                "metadata", "name", "note"};
    for (auto it = doc.begin(); it != doc.end(); ++it)
    {
        if (!known.count(it.key()))
        {
            r.Fail(it.key(), "unknown field (a typo?); known fields: format, scene, uav, "
                             "demands_mbps, run, seed, duration_s, warmup_s, radio, metadata, name, note");
        }
    }
    CheckFormat(r, doc, kRunFormat, "");

    const json& scene = r.Require(doc, "scene", "");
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
    else if (scene.is_object())
    {
        spec.sceneSource = "<inline>";
        ReadScene(r, scene, "scene", spec);
    }
    else
    {
        r.Fail("scene", "expected a path to a scene file or an inline scene object, got " +
                            TypeName(scene));
    }

    spec.uav = r.Point3(r.Require(doc, "uav", ""), "uav");
    if (spec.uav.z <= 0)
    {
        r.Fail("uav[2]", "the UAV's height must be > 0");
    }
    if (!InVenue(spec, spec.uav))
    {
        r.Fail("uav", "the UAV lies outside the scene's venue (x " + Range(spec.venue[0]) + ", y " +
                          Range(spec.venue[1]) + ", z " + Range(spec.venue[2]) + "); move it inside");
    }
    for (const auto& b : spec.buildings)
    {
        if (b.IsInside(spec.uav))
        {
            r.Fail("uav", "the UAV is inside building '" + b.GetId() + "'; move it outside or above the roof");
        }
    }

    const json& demands = r.Require(doc, "demands_mbps", "");
    if (!demands.is_object())
    {
        r.Fail("demands_mbps", "expected an object {\"UE id\": Mbit/s, ...}, got " + TypeName(demands));
    }
    for (auto it = demands.begin(); it != demands.end(); ++it)
    {
        const std::string f = "demands_mbps." + it.key();
        auto ue = std::find_if(spec.ues.begin(), spec.ues.end(),
                               [&it](const UeSpec& u) { return u.id == it.key(); });
        if (ue == spec.ues.end())
        {
            std::string list;
            for (const auto& u : spec.ues)
            {
                list += (list.empty() ? "" : ", ") + u.id;
            }
            r.Fail(f, "unknown UE '" + it.key() + "'; the scene's UEs are: " + list);
        }
        double d = r.Number(it.value(), f);
        if (d != 0 && (d < kMinDemandMbps || d > kMaxDemandMbps))
        {
            r.Fail(f, "is " + Num(d) + "; a demand must be in [" + Num(kMinDemandMbps) + ", " +
                          Num(kMaxDemandMbps) + "] Mbit/s, or 0 for a UE that sends nothing");
        }
        ue->demandMbps = d;
    }

    if (doc.contains("run"))
    {
        int64_t run = r.Integer(doc["run"], "run");
        if (run < 1 || run > 4294967295LL)
        {
            r.Fail("run", "must be a positive integer");
        }
        spec.run = static_cast<uint32_t>(run);
    }
    if (doc.contains("seed"))
    {
        int64_t seed = r.Integer(doc["seed"], "seed");
        if (seed < 1 || seed > 4294967295LL)
        {
            r.Fail("seed", "must be a positive integer");
        }
        spec.seed = static_cast<uint32_t>(seed);
    }
    if (doc.contains("duration_s"))
    {
        spec.durationS = r.Number(doc["duration_s"], "duration_s");
        if (spec.durationS <= 0 || spec.durationS > kMaxDurationS)
        {
            r.Fail("duration_s", "is " + Num(spec.durationS) + "; it must be > 0 and at most " +
                                     Num(kMaxDurationS) + " s");
        }
    }
    if (doc.contains("warmup_s"))
    {
        spec.warmupS = r.Number(doc["warmup_s"], "warmup_s");
    }
    if (spec.warmupS < 0)
    {
        r.Fail("warmup_s", "must be >= 0");
    }
    if (spec.durationS <= spec.warmupS)
    {
        r.Fail("duration_s", "must be greater than warmup_s (" + Num(spec.warmupS) +
                                 "): it is the total simulated time, warm-up included");
    }
    if (doc.contains("radio"))
    {
        ReadRadio(r, doc["radio"], spec);
    }
    return spec;
}

} // namespace vtopa
} // namespace ns3
