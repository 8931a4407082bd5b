/*
 * SPDX-License-Identifier: GPL-2.0-only
 */
#include "obstacle-aware-propagation-loss-model.h"

#include "ns3/double.h"
#include "ns3/enum.h"
#include "ns3/log.h"
#include "ns3/mobility-model.h"

#include <algorithm>

namespace ns3
{

NS_LOG_COMPONENT_DEFINE("ObstacleAwarePropagationLossModel");

NS_OBJECT_ENSURE_REGISTERED(ObstacleAwarePropagationLossModel);

TypeId
ObstacleAwarePropagationLossModel::GetTypeId()
{
    using M = ObstacleAwarePropagationLossModel;
    static TypeId tid =
        TypeId("ns3::ObstacleAwarePropagationLossModel")
            .SetParent<PropagationLossModel>()
            .SetGroupName("Propagation")
            .AddConstructor<M>()
            .AddAttribute("Frequency",
                          "The carrier frequency in Hz, used by both the LoS and the NLoS model "
                          "(5250 MHz is the centre of 802.11 channel 50).",
                          DoubleValue(5250e6),
                          MakeDoubleAccessor(&M::SetFrequency, &M::GetFrequency),
                          MakeDoubleChecker<double>(1.0))
            .AddAttribute("Environment",
                          "ItuR1411NlosOverRooftop: environment scenario.",
                          EnumValue(UrbanEnvironment),
                          MakeEnumAccessor(&M::SetEnvironment, &M::GetEnvironment),
                          MakeEnumChecker(UrbanEnvironment,
                                          "Urban",
                                          SubUrbanEnvironment,
                                          "SubUrban",
                                          OpenAreasEnvironment,
                                          "OpenAreas"))
            .AddAttribute("CitySize",
                          "ItuR1411NlosOverRooftop: dimension of the city.",
                          EnumValue(LargeCity),
                          MakeEnumAccessor(&M::SetCitySize, &M::GetCitySize),
                          MakeEnumChecker(SmallCity, "Small", MediumCity, "Medium", LargeCity, "Large"))
            .AddAttribute("RooftopLevel",
                          "ItuR1411NlosOverRooftop: height of the rooftop level in metres "
                          "(ITU-R P.1411 h_r).",
                          DoubleValue(20.0),
                          MakeDoubleAccessor(&M::SetRooftopLevel, &M::GetRooftopLevel),
                          MakeDoubleChecker<double>(0.0, 90.0))
            .AddAttribute("StreetsOrientation",
                          "ItuR1411NlosOverRooftop: orientation of the streets in degrees [0, 90] "
                          "with respect to the direction of propagation (ITU-R P.1411 phi).",
                          DoubleValue(45.0),
                          MakeDoubleAccessor(&M::SetStreetsOrientation, &M::GetStreetsOrientation),
                          MakeDoubleChecker<double>(0.0, 90.0))
            .AddAttribute("StreetsWidth",
                          "ItuR1411NlosOverRooftop: width of the streets in metres (ITU-R P.1411 w).",
                          DoubleValue(20.0),
                          MakeDoubleAccessor(&M::SetStreetsWidth, &M::GetStreetsWidth),
                          MakeDoubleChecker<double>(0.0, 1000.0))
            .AddAttribute("BuildingsExtend",
                          "ItuR1411NlosOverRooftop: distance in metres over which the buildings "
                          "extend (ITU-R P.1411 l).",
                          DoubleValue(80.0),
                          MakeDoubleAccessor(&M::SetBuildingsExtend, &M::GetBuildingsExtend),
                          MakeDoubleChecker<double>())
            .AddAttribute("BuildingSeparation",
                          "ItuR1411NlosOverRooftop: average separation between buildings in "
                          "metres (ITU-R P.1411 b).",
                          DoubleValue(50.0),
                          MakeDoubleAccessor(&M::SetBuildingSeparation, &M::GetBuildingSeparation),
                          MakeDoubleChecker<double>());
    return tid;
}

ObstacleAwarePropagationLossModel::ObstacleAwarePropagationLossModel()
    : m_frequency(5250e6),
      m_los(CreateObject<ItuR1411LosPropagationLossModel>()),
      m_nlos(CreateObject<ItuR1411NlosOverRooftopPropagationLossModel>()),
      m_decisions(0)
{
    NS_LOG_FUNCTION(this);
}

ObstacleAwarePropagationLossModel::~ObstacleAwarePropagationLossModel()
{
    NS_LOG_FUNCTION(this);
}

void
ObstacleAwarePropagationLossModel::AddBuilding(const BuildingPrism& building)
{
    NS_LOG_FUNCTION(this << building.GetId());
    m_buildings.push_back(building);
    m_cache.clear();
}

const std::vector<BuildingPrism>&
ObstacleAwarePropagationLossModel::GetBuildings() const
{
    return m_buildings;
}

bool
ObstacleAwarePropagationLossModel::IsLineOfSight(const Vector& a, const Vector& b) const
{
    for (const auto& building : m_buildings)
    {
        if (building.BlocksSegment(a, b))
        {
            NS_LOG_LOGIC("segment " << a << " - " << b << " blocked by " << building.GetId());
            return false;
        }
    }
    return true;
}

bool
ObstacleAwarePropagationLossModel::IsLineOfSight(Ptr<MobilityModel> a, Ptr<MobilityModel> b) const
{
    // LoS is symmetric: one entry per unordered pair.
    if (PeekPointer(b) < PeekPointer(a))
    {
        std::swap(a, b);
    }
    Vector pa = a->GetPosition();
    Vector pb = b->GetPosition();
    auto key = std::make_pair(PeekPointer(a), PeekPointer(b));
    auto it = m_cache.find(key);
    if (it != m_cache.end() && it->second.a == pa && it->second.b == pb)
    {
        return it->second.los;
    }
    bool los = IsLineOfSight(pa, pb);
    ++m_decisions;
    NS_LOG_DEBUG("LoS decision " << pa << " - " << pb << ": " << (los ? "LoS" : "NLoS"));
    m_cache[key] = CachedDecision{pa, pb, los};
    return los;
}

double
ObstacleAwarePropagationLossModel::GetLoss(Ptr<MobilityModel> a, Ptr<MobilityModel> b) const
{
    if (a->GetPosition().z <= 0 || b->GetPosition().z <= 0)
    {
        NS_FATAL_ERROR("ObstacleAwarePropagationLossModel: both antennas must be above the "
                       "ground (z > 0) for the ITU-R P.1411 models; got z = "
                       << a->GetPosition().z << " and " << b->GetPosition().z);
    }
    return IsLineOfSight(a, b) ? m_los->GetLoss(a, b) : m_nlos->GetLoss(a, b);
}

uint64_t
ObstacleAwarePropagationLossModel::GetDecisionCount() const
{
    return m_decisions;
}

double
ObstacleAwarePropagationLossModel::DoCalcRxPower(double txPowerDbm,
                                                 Ptr<MobilityModel> a,
                                                 Ptr<MobilityModel> b) const
{
    return txPowerDbm - GetLoss(a, b);
}

int64_t
ObstacleAwarePropagationLossModel::DoAssignStreams(int64_t /* stream */)
{
    return 0; // deterministic
}

void
ObstacleAwarePropagationLossModel::SetFrequency(double frequency)
{
    m_frequency = frequency;
    m_los->SetAttribute("Frequency", DoubleValue(frequency));
    m_nlos->SetAttribute("Frequency", DoubleValue(frequency));
}

double
ObstacleAwarePropagationLossModel::GetFrequency() const
{
    return m_frequency;
}

void
ObstacleAwarePropagationLossModel::SetEnvironment(EnvironmentType environment)
{
    m_nlos->SetAttribute("Environment", EnumValue(environment));
}

EnvironmentType
ObstacleAwarePropagationLossModel::GetEnvironment() const
{
    EnumValue value;
    m_nlos->GetAttribute("Environment", value);
    return static_cast<EnvironmentType>(value.Get());
}

void
ObstacleAwarePropagationLossModel::SetCitySize(CitySize citySize)
{
    m_nlos->SetAttribute("CitySize", EnumValue(citySize));
}

CitySize
ObstacleAwarePropagationLossModel::GetCitySize() const
{
    EnumValue value;
    m_nlos->GetAttribute("CitySize", value);
    return static_cast<CitySize>(value.Get());
}

void
ObstacleAwarePropagationLossModel::SetNlosDouble(const std::string& name, double value)
{
    m_nlos->SetAttribute(name, DoubleValue(value));
}

double
ObstacleAwarePropagationLossModel::GetNlosDouble(const std::string& name) const
{
    DoubleValue value;
    m_nlos->GetAttribute(name, value);
    return value.Get();
}

void
ObstacleAwarePropagationLossModel::SetRooftopLevel(double value)
{
    SetNlosDouble("RooftopLevel", value);
}

double
ObstacleAwarePropagationLossModel::GetRooftopLevel() const
{
    return GetNlosDouble("RooftopLevel");
}

void
ObstacleAwarePropagationLossModel::SetStreetsOrientation(double value)
{
    SetNlosDouble("StreetsOrientation", value);
}

double
ObstacleAwarePropagationLossModel::GetStreetsOrientation() const
{
    return GetNlosDouble("StreetsOrientation");
}

void
ObstacleAwarePropagationLossModel::SetStreetsWidth(double value)
{
    SetNlosDouble("StreetsWidth", value);
}

double
ObstacleAwarePropagationLossModel::GetStreetsWidth() const
{
    return GetNlosDouble("StreetsWidth");
}

void
ObstacleAwarePropagationLossModel::SetBuildingsExtend(double value)
{
    SetNlosDouble("BuildingsExtend", value);
}

double
ObstacleAwarePropagationLossModel::GetBuildingsExtend() const
{
    return GetNlosDouble("BuildingsExtend");
}

void
ObstacleAwarePropagationLossModel::SetBuildingSeparation(double value)
{
    SetNlosDouble("BuildingSeparation", value);
}

double
ObstacleAwarePropagationLossModel::GetBuildingSeparation() const
{
    return GetNlosDouble("BuildingSeparation");
}

} // namespace ns3
