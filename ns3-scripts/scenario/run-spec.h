/*
 * SPDX-License-Identifier: GPL-2.0-only
 *
 * The run spec (vtopa-run/1) read and validated into plain data.
 */
#ifndef VTOPA_RUN_SPEC_H
#define VTOPA_RUN_SPEC_H

#include "../model/building-prism.h"

#include "ns3/vector.h"

#include <cstdint>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace ns3
{
namespace vtopa
{

/// A spec that cannot be run; the message names the file and the field.
class SpecError : public std::runtime_error
{
  public:
    using std::runtime_error::runtime_error;
};

/// One UE of the scene.
struct UeSpec
{
    std::string id;
    Vector position;
    double demandMbps; //!< 0 when demands_mbps does not name it: it sends nothing
    int uav{-1};       //!< the index of the UAV it associates with; -1 until "strongest" resolves it
};

/// One UAV: an access point on its own 5 GHz channel, with its own SSID.
struct UavSpec
{
    Vector position;
    uint16_t channelNumber{};      //!< of radio.channelWidthMhz
    uint16_t centreFrequencyMhz{}; //!< of the channel, from ns-3's table
};

/// Radio settings: the spec's "radio" object, each unset one at its default in
/// harness/run-schema.json (LoadRunSpec sets every field).
struct RadioSpec
{
    uint16_t channelNumber{};
    uint16_t channelWidthMhz{};
    uint16_t guardIntervalNs{};
    double txPowerDbm{};
    double txGainDbi{};
    double rxGainDbi{};
    double rxNoiseFigureDb{};
    uint32_t packetSizeBytes{};
    std::string stationManager;
    uint16_t centreFrequencyMhz{}; //!< of the channel (number, width), from ns-3's table
    std::optional<double> frequencyHz; //!< propagation frequency: only the channel's centre is accepted
    // ITU-R P.1411 over-rooftop parameters; unset ones are derived from the scene.
    std::optional<double> rooftopLevelM;
    std::optional<double> streetWidthM;
    std::optional<double> buildingSeparationM;
    std::optional<double> streetOrientationDeg;
    std::optional<double> buildingsExtendM;
    std::string environment;
    std::string citySize;
    // Queues (defaults: ns-3.37's): FqCoDelQueueDisc::MaxSize (one FqCoDel per
    // device queue under an mq root, as Ipv4AddressHelper installs),
    // WifiMacQueue::MaxSize and WifiMacQueue::MaxDelay.
    uint32_t tcQueueMaxPackets{};
    uint32_t macQueueMaxPackets{};
    double macQueueMaxDelayMs{};
};

/// Everything one simulation run needs.
struct RunSpec
{
    std::string specPath;
    std::string sceneSource; //!< the scene's file, or "<inline>"
    std::string sceneName;
    double venue[3][2];
    std::vector<BuildingPrism> buildings;
    std::vector<UeSpec> ues; //!< in the scene's order
    Vector uav; //!< the first UAV's position (the only one of a spec with "uav")
    std::vector<UavSpec> uavs; //!< every UAV; one for a spec with "uav"
    bool multiUav{};           //!< the spec gave "uavs": the result has uavs[] and each UE's uav
    bool coChannel{};          //!< UAVs may share a channel
    std::string association;   //!< "assigned" (uavs[k].ues) or "strongest" (received power)
    uint32_t run{}; //!< run, seed, durationS, warmupS: defaults in harness/run-schema.json
    uint32_t seed{};
    double durationS{};
    double warmupS{};
    RadioSpec radio;
};

/**
 * \brief Read and validate a run spec against harness/run-schema.json and its scene
 *        against scenes/scene-schema.json (the files the Python readers use), then
 *        check what spans fields (the scene's geometry, the UAV, the channel).
 * \param path the spec file
 * \return the spec
 * \throws SpecError naming the file and field of the first problem found
 */
RunSpec LoadRunSpec(const std::string& path);

/**
 * \brief The non-overlapping 5 GHz channels of a width, in the order UAVs get them
 *        (as optimizer/channels.py): 160 MHz 50, 114; 80 MHz 42, 58, 106, 122, 138, 155.
 * \param widthMhz 20, 40, 80 or 160
 * \return the channel numbers (empty for another width)
 */
const std::vector<uint16_t>& NonOverlappingChannels(uint16_t widthMhz);

} // namespace vtopa
} // namespace ns3

#endif /* VTOPA_RUN_SPEC_H */
