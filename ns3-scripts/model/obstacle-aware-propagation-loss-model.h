/*
 * SPDX-License-Identifier: GPL-2.0-only
 */
#ifndef VTOPA_OBSTACLE_AWARE_PROPAGATION_LOSS_MODEL_H
#define VTOPA_OBSTACLE_AWARE_PROPAGATION_LOSS_MODEL_H

#include "building-prism.h"

#include "ns3/itu-r-1411-los-propagation-loss-model.h"
#include "ns3/itu-r-1411-nlos-over-rooftop-propagation-loss-model.h"
#include "ns3/propagation-environment.h"
#include "ns3/propagation-loss-model.h"

#include <map>
#include <utility>
#include <vector>

namespace ns3
{

class MobilityModel;

/**
 * \ingroup propagation
 * \brief ITU-R P.1411 path loss with the LoS/NLoS decision taken from the
 * scene's buildings.
 *
 * The model holds the buildings as polygonal prisms (BuildingPrism).  For
 * each link it tests whether the straight segment between the two antennas
 * passes through a prism (Möller–Trumbore against the triangulated walls and
 * roofs) and delegates to ItuR1411LosPropagationLossModel (ITU-R P.1411
 * Sec. 4.1.1, LoS within street canyons) when it does not, or to
 * ItuR1411NlosOverRooftopPropagationLossModel (ITU-R P.1411 Sec. 4.2.1,
 * propagation over rooftops) when it does.  The decision is cached per node
 * pair and recomputed when either node has moved since.
 *
 * Both delegates' attributes are exposed here under their own names; the
 * frequency is shared.  The scenario program sets RooftopLevel,
 * StreetsWidth, BuildingSeparation and BuildingsExtend from the scene (see
 * docs/simulator.md for the rule).
 */
class ObstacleAwarePropagationLossModel : public PropagationLossModel
{
  public:
    /**
     * \brief Get the type ID.
     * \return the object TypeId
     */
    static TypeId GetTypeId();

    ObstacleAwarePropagationLossModel();
    ~ObstacleAwarePropagationLossModel() override;

    ObstacleAwarePropagationLossModel(const ObstacleAwarePropagationLossModel&) = delete;
    ObstacleAwarePropagationLossModel& operator=(const ObstacleAwarePropagationLossModel&) =
        delete;

    /**
     * \brief Add a building; clears the cached LoS decisions.
     * \param building the prism
     */
    void AddBuilding(const BuildingPrism& building);

    /// \return the buildings added so far
    const std::vector<BuildingPrism>& GetBuildings() const;

    /**
     * \brief Uncached LoS test of a segment against every building.
     * \param a one antenna position
     * \param b the other antenna position
     * \return true when no building blocks the segment
     */
    bool IsLineOfSight(const Vector& a, const Vector& b) const;

    /**
     * \brief Cached LoS decision for a pair of nodes.
     * \param a one node's mobility
     * \param b the other node's mobility
     * \return true when no building blocks the segment between them
     */
    bool IsLineOfSight(Ptr<MobilityModel> a, Ptr<MobilityModel> b) const;

    /**
     * \brief Path loss in dB of the link, from the delegate its LoS state selects.
     * \param a one node's mobility
     * \param b the other node's mobility
     * \return the loss in dB (positive)
     */
    double GetLoss(Ptr<MobilityModel> a, Ptr<MobilityModel> b) const;

    /// \return how many LoS decisions were computed (cache misses)
    uint64_t GetDecisionCount() const;

    /// \param frequency the carrier frequency in Hz, for both delegates
    void SetFrequency(double frequency);
    /// \return the carrier frequency in Hz
    double GetFrequency() const;

  private:
    double DoCalcRxPower(double txPowerDbm,
                         Ptr<MobilityModel> a,
                         Ptr<MobilityModel> b) const override;
    int64_t DoAssignStreams(int64_t stream) override;

    void SetEnvironment(EnvironmentType environment);
    EnvironmentType GetEnvironment() const;
    void SetCitySize(CitySize citySize);
    CitySize GetCitySize() const;
    void SetNlosDouble(const std::string& name, double value);
    double GetNlosDouble(const std::string& name) const;
    void SetRooftopLevel(double value);
    double GetRooftopLevel() const;
    void SetStreetsOrientation(double value);
    double GetStreetsOrientation() const;
    void SetStreetsWidth(double value);
    double GetStreetsWidth() const;
    void SetBuildingsExtend(double value);
    double GetBuildingsExtend() const;
    void SetBuildingSeparation(double value);
    double GetBuildingSeparation() const;

    /// A cached decision and the positions it was taken at.
    struct CachedDecision
    {
        Vector a;
        Vector b;
        bool los;
    };

    double m_frequency;                                   //!< carrier frequency in Hz
    Ptr<ItuR1411LosPropagationLossModel> m_los;           //!< delegate for LoS links
    Ptr<ItuR1411NlosOverRooftopPropagationLossModel> m_nlos; //!< delegate for NLoS links
    std::vector<BuildingPrism> m_buildings;               //!< the obstacles
    mutable std::map<std::pair<const MobilityModel*, const MobilityModel*>, CachedDecision>
        m_cache;                                          //!< LoS decisions per node pair
    mutable uint64_t m_decisions;                         //!< cache misses so far
};

} // namespace ns3

#endif /* VTOPA_OBSTACLE_AWARE_PROPAGATION_LOSS_MODEL_H */
