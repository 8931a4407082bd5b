/*
 * SPDX-License-Identifier: GPL-2.0-only
 *
 * The network of one VTOPA run, built from a run spec: the UAV access points
 * (one, or several on their own channels and SSIDs), one station per UE with a demand, the obstacle-aware channel, UDP CBR
 * uplink and the traffic ledger. The scenario program (vtopa-scenario) runs
 * it in one go; the co-simulation (harness/cosim, through cppyy) steps it
 * slot by slot, moving the nodes and changing the demands in between.
 */
#ifndef VTOPA_SCENARIO_NETWORK_H
#define VTOPA_SCENARIO_NETWORK_H

#include "../model/obstacle-aware-propagation-loss-model.h"
#include "itu-parameters.h"
#include "run-spec.h"
#include "traffic-ledger.h"

#include "ns3/application-container.h"
#include "ns3/ipv4-address.h"
#include "ns3/net-device-container.h"
#include "ns3/node-container.h"
#include "ns3/object.h"
#include "ns3/phy-entity.h"
#include "ns3/ssid.h"
#include "ns3/yans-wifi-channel.h"
#include "ns3/vector.h"
#include "ns3/wifi-tx-vector.h"

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace ns3
{
namespace vtopa
{

/// What one UE did in one slot of a stepped run (ScenarioNetwork::EndSlot).
struct SlotStats
{
    uint64_t txPackets = 0;  //!< datagrams its application sent in the slot
    uint64_t rxPackets = 0;  //!< datagrams the UAV received in the slot
    uint64_t rxBytes = 0;    //!< their payload
    uint64_t lostPackets = 0; //!< queue, MAC and ARP drops in the slot
    double meanDelayMs = -1; //!< mean one-way delay of the slot's received datagrams; -1: none
    int mcs = -1;            //!< the VHT MCS most used by its data frames in the slot; -1: none
};

/// The link of one UE to its UAV at the current positions (ScenarioNetwork::GetLink).
struct LinkState
{
    bool los = false;
    double distanceM = 0;
    double pathLossDb = 0;
    double rxPowerDbm = 0;
    double snrDb = 0;
};

/// UAV \p k's SSID: "vtopa" for the first (as with one UAV), then "vtopa-1", ...
Ssid UavSsid(std::size_t k);

/**
 * \brief Builds and runs the network of one run spec; a run can be stepped.
 *
 * Build() creates everything vtopa-scenario simulates, with the same random
 * streams in the same order, so a run stepped with RunUntil() and one run in
 * one go give the same packets. Between two RunUntil() calls the nodes can be
 * moved (SetUeMotion, SetUavMotion: with the attribute MobileNodes, each node
 * has a ConstantVelocityMobilityModel) and a UE's sending rate changed
 * (SetDemand); the loss model recomputes line of sight when a node moves.
 */
class ScenarioNetwork : public Object
{
  public:
    /**
     * \brief Get the type ID.
     * \return the object TypeId
     */
    static TypeId GetTypeId();

    ScenarioNetwork();
    ~ScenarioNetwork() override;

    /**
     * \brief Create the nodes, devices, stacks, applications and traces of \p spec.
     * Seeds ns-3's RNG with the spec's seed and run. Call once per simulation.
     * \param spec the validated run spec (LoadRunSpec)
     */
    void Build(const RunSpec& spec);

    /// Build from a spec file (LoadRunSpec; throws SpecError naming file and field).
    void BuildFromFile(const std::string& specPath);

    /**
     * \brief Run the simulation until the absolute time \p timeS (seconds).
     * \param timeS later than the current simulation time
     */
    void RunUntil(double timeS);

    /// \return the current simulation time (s)
    double Now() const;

    /// \return the number of stations (the UEs with a demand in the spec, in its order)
    std::size_t GetNUes() const;
    /// \return the scene id of station \p i
    std::string GetUeId(std::size_t i) const;

    /**
     * \brief Put UE \p i at \p position moving at \p velocity (m/s; needs MobileNodes
     * unless the velocity is zero).
     */
    void SetUeMotion(std::size_t i, const Vector& position, const Vector& velocity);
    /// Put UAV \p k at \p position moving at \p velocity (m/s).
    void SetUavMotion(std::size_t k, const Vector& position, const Vector& velocity);
    /// \return UE \p i's position now
    Vector GetUePosition(std::size_t i) const;
    /// \return UAV \p k's position now
    Vector GetUavPosition(std::size_t k) const;
    /// \return the number of UAVs
    std::size_t GetNUavs() const;
    /// \return the UAV station \p i belongs to (the spec's assignment, or the strongest at the start)
    std::size_t GetUeUav(std::size_t i) const;

    /**
     * \brief Change UE \p i's sending rate from now on (0: stop sending).
     *
     * A UE that sends changes its UdpClient's Interval (the datagram already
     * scheduled leaves at the old one); one that starts again gets a new
     * UdpClient; before the first RunUntil, a demand of 0 keeps the UE's
     * client from ever starting.
     * \param i the station
     * \param demandMbps the new demand, Mbit/s, >= 0
     */
    void SetDemand(std::size_t i, double demandMbps);
    /// \return UE \p i's current demand (Mbit/s)
    double GetDemand(std::size_t i) const;

    /// \return UE \p i's link to its UAV at the current positions (uplink loss)
    LinkState GetLink(std::size_t i) const;

    /**
     * \brief What each UE did since the previous call (or the start): the
     * ledger's counters of the slot, its mean delay and most used MCS.
     * \return one entry per station
     */
    std::vector<SlotStats> EndSlot();

    /// \return the traffic ledger (its window is the spec's [warm-up, duration])
    const TrafficLedger& GetLedger() const;
    /// \return the most used VHT MCS of UE \p i's data frames in the window, -1 for none
    int GetWindowMcs(std::size_t i) const;
    /// \return the channel's noise power (dBm) at the PHY's width and noise figure
    double GetNoiseDbm() const;

    /// \return the loss model of UAV \p k's channel
    Ptr<ObstacleAwarePropagationLossModel> GetUavLossModel(std::size_t k) const;
    /// \return the LoS decisions of every channel's loss model so far
    uint64_t GetLosDecisionCount() const;
    /// \return the UAVs' nodes (0 .. K-1) and the stations
    NodeContainer GetUavNodes() const;
    NodeContainer GetUeNodes() const;
    NetDeviceContainer GetUavDevices() const;
    NetDeviceContainer GetUeDevices() const;
    /// \return the spec's UEs that send (in the stations' order)
    const std::vector<const UeSpec*>& GetActiveUes() const;
    /// \return the ids of the spec's UEs that send nothing
    const std::vector<std::string>& GetIdleUes() const;
    /// \return the ITU parameters in use (derived from the scene, or the spec's)
    const ItuParameters& GetItuParameters() const;

  private:
    void DoDispose() override;
    /// Install a UdpClient on station \p i sending from now at \p demandMbps.
    Ptr<Application> InstallClient(std::size_t i, double demandMbps, Time start, Time stop);

    bool m_mobileNodes; //!< ConstantVelocityMobilityModel instead of ConstantPosition
    bool m_assignStackStreams; //!< fixed streams for the internet stacks' random variables
    RunSpec m_spec;
    bool m_built = false;
    bool m_started = false;
    std::vector<const UeSpec*> m_active;
    std::vector<std::string> m_idle;
    ItuParameters m_itu;
    std::map<uint16_t, Ptr<YansWifiChannel>> m_channels; //!< channel number -> its channel
    std::map<uint16_t, Ptr<ObstacleAwarePropagationLossModel>> m_losses; //!< ... and loss model
    std::vector<Ptr<ObstacleAwarePropagationLossModel>> m_uavLoss; //!< per UAV
    std::vector<std::size_t> m_ueUav;          //!< each station's UAV
    std::vector<Ipv4Address> m_uavAddresses;   //!< each UAV's address
    NodeContainer m_uav;
    NodeContainer m_stas;
    NetDeviceContainer m_uavDevices;
    NetDeviceContainer m_staDevices;
    std::vector<uint16_t> m_ports;
    std::vector<Ptr<Application>> m_clients; //!< each station's current UdpClient
    std::vector<double> m_demands;           //!< each station's current demand (Mbit/s)
    std::vector<Time> m_startTimes;          //!< each station's first client's start
    std::unique_ptr<TrafficLedger> m_ledger;
    /// Per station: VHT MCS -> data frames sent in the window (all of the run) ...
    std::vector<std::map<uint8_t, uint64_t>> m_mcsWindow;
    /// ... and since the last EndSlot.
    std::vector<std::map<uint8_t, uint64_t>> m_mcsSlot;
    std::vector<UeCounters> m_lastCounters; //!< the ledger at the last EndSlot
    std::vector<std::size_t> m_lastDelays;  //!< delays already reported, per station

    void CountTxMcs(std::size_t i,
                    Ptr<const Packet> packet,
                    uint16_t channelFreqMhz,
                    WifiTxVector txVector,
                    MpduInfo aMpdu,
                    uint16_t staId);
};

} // namespace vtopa
} // namespace ns3

#endif /* VTOPA_SCENARIO_NETWORK_H */
