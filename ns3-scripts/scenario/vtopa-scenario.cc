/*
 * SPDX-License-Identifier: GPL-2.0-only
 *
 * One VTOPA simulation run (the network: scenario-network.h, which the
 * co-simulation steps slot by slot): one UAV, or several (each on its own channel and
 * SSID), as 802.11ac access points receiving UDP CBR uplink from every UE
 * with a demand, each link LoS or NLoS by the scene's buildings
 * (ObstacleAwarePropagationLossModel), measured at the UAVs' sinks over the
 * window [warm-up, duration] (TrafficLedger).
 *
 *   vtopa-scenario --spec=SPEC.json --result=RESULT.json
 *
 * Exit status: 0 on success, 2 when the spec is invalid (the message names
 * the file and the field), 1 on any other failure.
 */
#include "../model/obstacle-aware-propagation-loss-model.h"
#include "input-schema.h"
#include "itu-parameters.h"
#include "run-spec.h"
#include "scenario-network.h"
#include "traffic-ledger.h"

#include "ns3/applications-module.h"
#include "ns3/core-module.h"
#include "ns3/internet-module.h"
#include "ns3/mobility-module.h"
#include "ns3/network-module.h"
#include "ns3/traffic-control-module.h"
#include "ns3/wifi-module.h"

#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <unistd.h>

#ifndef VTOPA_NS3_VERSION
#define VTOPA_NS3_VERSION "unknown"
#endif

using namespace ns3;
using json = nlohmann::json;

NS_LOG_COMPONENT_DEFINE("VtopaScenario");

namespace
{

/// A UE counts as served when it receives this share of min(its demand, what the best-off
/// other UE of its UAV receives); alone on its UAV, of its demand (optimizer/service.py).
const double kServedFraction = 0.1;

/// How many of one UAV's UEs, given as (received, demand) in Mbit/s, are served.
uint64_t
CountServed(const std::vector<std::pair<double, double>>& ues)
{
    uint64_t served = 0;
    for (std::size_t i = 0; i < ues.size(); ++i)
    {
        const double got = ues[i].first;
        const double demand = ues[i].second;
        if (demand <= 0.0 || got <= 0.0)
        {
            continue;
        }
        bool hasOther = false;
        double bestOther = 0.0;
        for (std::size_t j = 0; j < ues.size(); ++j)
        {
            if (j != i && ues[j].second > 0.0)
            {
                bestOther = hasOther ? std::max(bestOther, ues[j].first) : ues[j].first;
                hasOther = true;
            }
        }
        const double reference = hasOther ? std::min(demand, std::max(bestOther, 0.0)) : demand;
        served += got >= kServedFraction * reference * (1 - 1e-9) ? 1 : 0;
    }
    return served;
}

/// Round to a fixed number of decimals so results print stably.
double
Round(double x, int decimals = 6)
{
    double scale = std::pow(10.0, decimals);
    return std::round(x * scale) / scale;
}

void
WriteAtomically(const std::string& path, const json& doc)
{
    std::string tmp = path + ".tmp." + std::to_string(::getpid());
    {
        std::ofstream out(tmp);
        if (!out)
        {
            throw std::runtime_error(path + ": cannot write the result file");
        }
        out << doc.dump(2) << "\n";
        out.close();
        if (!out)
        {
            throw std::runtime_error(path + ": writing the result file failed");
        }
    }
    if (std::rename(tmp.c_str(), path.c_str()) != 0)
    {
        std::remove(tmp.c_str());
        throw std::runtime_error(path + ": cannot move the result into place");
    }
}

/// The queues as they are configured on \p device, read back from ns-3.
json
QueuesJson(Ptr<NetDevice> device)
{
    Ptr<QueueDisc> root =
        device->GetNode()->GetObject<TrafficControlLayer>()->GetRootQueueDiscOnDevice(device);
    Ptr<QueueDisc> leaf =
        root->GetNQueueDiscClasses() > 0 ? root->GetQueueDiscClass(0)->GetQueueDisc() : root;
    Ptr<WifiMacQueue> macQueue = DynamicCast<WifiNetDevice>(device)->GetMac()->GetTxopQueue(AC_BE);
    return {
        {"tc_root_queue_disc", root->GetInstanceTypeId().GetName()},
        {"tc_queue_disc", leaf->GetInstanceTypeId().GetName()},
        {"tc_queue_discs", std::max<std::size_t>(root->GetNQueueDiscClasses(), 1)},
        {"tc_queue_max_packets", leaf->GetMaxSize().GetValue()},
        {"mac_queue", "ns3::WifiMacQueue"},
        {"mac_queue_max_packets", macQueue->GetMaxSize().GetValue()},
        {"mac_queue_max_delay_ms", Round(macQueue->GetMaxDelay().GetSeconds() * 1e3)},
    };
}

json
OrNull(const std::optional<double>& x)
{
    return x ? json(Round(*x)) : json(nullptr);
}

/// The measurement of a set of UEs (one, or all of them): counts, throughput, delay.
json
MeasurementJson(const std::vector<const vtopa::UeCounters*>& ues, double offeredMbps, double windowS)
{
    uint64_t tx = 0;
    uint64_t rx = 0;
    uint64_t rxBytes = 0;
    uint64_t queueDrops = 0;
    uint64_t macDrops = 0;
    uint64_t arpDrops = 0;
    std::vector<double> delays;
    for (const vtopa::UeCounters* c : ues)
    {
        tx += c->txPackets;
        rx += c->rxPackets;
        rxBytes += c->rxBytes;
        queueDrops += c->queueDrops;
        macDrops += c->macDrops;
        arpDrops += c->arpDrops;
        delays.insert(delays.end(), c->delaysS.begin(), c->delaysS.end());
    }
    vtopa::DelayStats delay = vtopa::TrafficLedger::Summarise(delays);
    return {
        {"offered_mbps", Round(offeredMbps)},
        {"throughput_mbps", Round(rxBytes * 8.0 / windowS / 1e6)},
        {"mean_delay_ms", OrNull(delay.meanMs)},
        {"p50_delay_ms", OrNull(delay.p50Ms)},
        {"p95_delay_ms", OrNull(delay.p95Ms)},
        {"tx_packets", tx},
        {"rx_packets", rx},
        {"queue_drops", queueDrops},
        {"mac_drops", macDrops},
        {"arp_drops", arpDrops},
        {"lost_packets", queueDrops + macDrops + arpDrops},
    };
}

/// The UAV a STA is associated with at the end of the run (by BSSID), or null.
json
AssociatedUav(Ptr<NetDevice> staDevice, const NetDeviceContainer& uavDevices)
{
    Ptr<StaWifiMac> mac = DynamicCast<StaWifiMac>(DynamicCast<WifiNetDevice>(staDevice)->GetMac());
    if (!mac || !mac->IsAssociated())
    {
        return nullptr;
    }
    Mac48Address bssid = mac->GetBssid(0);
    for (std::size_t k = 0; k < uavDevices.GetN(); ++k)
    {
        if (Mac48Address::ConvertFrom(uavDevices.Get(k)->GetAddress()) == bssid)
        {
            return k;
        }
    }
    return nullptr;
}

/// The PHY of a device as it really operates, read back from ns-3.
json
ChannelJson(Ptr<NetDevice> device)
{
    Ptr<WifiPhy> phy = DynamicCast<WifiNetDevice>(device)->GetPhy();
    return {
        {"channel_number", phy->GetChannelNumber()},
        {"channel_width_mhz", phy->GetChannelWidth()},
        {"frequency_mhz", phy->GetFrequency()},
    };
}

json
Run(const vtopa::RunSpec& spec)
{
    auto wallStart = std::chrono::steady_clock::now();
    const vtopa::RadioSpec& radio = spec.radio;
    // The network, built by the scenario library the co-simulation steps too.
    Ptr<vtopa::ScenarioNetwork> net = CreateObject<vtopa::ScenarioNetwork>();
    net->Build(spec);
    const std::size_t nUavs = net->GetNUavs();
    const std::vector<const vtopa::UeSpec*>& active = net->GetActiveUes();
    const std::vector<std::string>& idle = net->GetIdleUes();
    const vtopa::ItuParameters& itu = net->GetItuParameters();
    NodeContainer uav = net->GetUavNodes();
    NodeContainer stas = net->GetUeNodes();
    NetDeviceContainer uavDevices = net->GetUavDevices();
    NetDeviceContainer staDevices = net->GetUeDevices();
    const vtopa::TrafficLedger& ledger = net->GetLedger();

    // What the UAV receives in [warm-up, duration] is measured, whenever it
    // was sent: no drain, the run ends with the window.
    Simulator::Stop(Seconds(spec.durationS));

    auto runStart = std::chrono::steady_clock::now();
    Simulator::Run();
    double runSeconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - runStart).count();
    uint64_t events = Simulator::GetEventCount();

    // The PHY as it really operates, read back from the (first) UAV's device.
    Ptr<WifiNetDevice> apDev = DynamicCast<WifiNetDevice>(uavDevices.Get(0));
    Ptr<WifiPhy> apPhy = apDev->GetPhy();
    const double noiseDbm = net->GetNoiseDbm();
    json phyJson = {
        {"standard", "802.11ac"},
        {"channel_number", apPhy->GetChannelNumber()},
        {"channel_width_mhz", apPhy->GetChannelWidth()},
        {"frequency_mhz", apPhy->GetFrequency()},
        {"guard_interval_ns",
         apDev->GetHtConfiguration()->GetShortGuardIntervalSupported() ? 400 : 800},
        {"tx_power_dbm", apPhy->GetTxPowerStart()},
        {"tx_gain_dbi", apPhy->GetTxGain()},
        {"rx_gain_dbi", apPhy->GetRxGain()},
        {"rx_noise_figure_db", radio.rxNoiseFigureDb},
        {"noise_dbm", Round(noiseDbm, 4)},
        {"station_manager", radio.stationManager},
    };
    json queuesJson = QueuesJson(active.empty() ? uavDevices.Get(0) : staDevices.Get(0));

    const double window = spec.durationS - spec.warmupS;
    json ues = json::array();
    std::vector<const vtopa::UeCounters*> all;
    std::vector<std::vector<const vtopa::UeCounters*>> byUav(nUavs);
    std::vector<double> offeredByUav(nUavs, 0.0);
    std::vector<json> assignedIds(nUavs, json::array());
    std::vector<json> associatedIds(nUavs, json::array());
    std::vector<std::vector<std::pair<double, double>>> receivedByUav(nUavs);
    double totalOffered = 0.0;
    for (size_t i = 0; i < active.size(); ++i)
    {
        const std::size_t k = net->GetUeUav(i);
        Ptr<ObstacleAwarePropagationLossModel> loss = net->GetUavLossModel(k);
        Ptr<MobilityModel> uavMob = uav.Get(k)->GetObject<MobilityModel>();
        Ptr<MobilityModel> ueMob = stas.Get(i)->GetObject<MobilityModel>();
        // Uplink: the UE transmits (ns-3 passes the sender first; it matters for
        // ItuR1411NlosOverRooftop when the UAV is below the rooftop level).
        double pathLoss = loss->GetLoss(ueMob, uavMob);
        double rxPower = radio.txPowerDbm + radio.txGainDbi + radio.rxGainDbi - pathLoss;
        int mostUsedMcs = net->GetWindowMcs(i);
        const Vector& p = active[i]->position;
        json ue = {
            {"id", active[i]->id},
            {"position", {p.x, p.y, p.z}},
            {"los", loss->IsLineOfSight(uavMob, ueMob)},
            {"distance_m", Round(uavMob->GetDistanceFrom(ueMob), 4)},
        };
        json measurement = MeasurementJson({&ledger.Get(i)}, active[i]->demandMbps, window);
        ue.update(measurement);
        ue.update(json{
            {"path_loss_db", Round(pathLoss, 4)},
            {"rx_power_dbm", Round(rxPower, 4)},
            {"snr_db", Round(rxPower - noiseDbm, 4)},
            {"mcs", mostUsedMcs >= 0 ? json(mostUsedMcs) : json(nullptr)},
        });
        if (spec.multiUav)
        {
            json associated = AssociatedUav(staDevices.Get(i), uavDevices);
            ue["assigned_uav"] = k;
            ue["uav"] = associated;
            assignedIds[k].push_back(active[i]->id);
            if (!associated.is_null())
            {
                associatedIds[associated.get<std::size_t>()].push_back(active[i]->id);
            }
            const double got = measurement["throughput_mbps"].get<double>();
            receivedByUav[k].emplace_back(got, active[i]->demandMbps);
        }
        ues.push_back(ue);
        all.push_back(&ledger.Get(i));
        byUav[k].push_back(&ledger.Get(i));
        offeredByUav[k] += active[i]->demandMbps;
        totalOffered += active[i]->demandMbps;
    }

    uint64_t losDecisions = net->GetLosDecisionCount();
    Ptr<ObstacleAwarePropagationLossModel> firstLoss = net->GetUavLossModel(0);
    json buildingsJson = json::array();
    for (const auto& b : spec.buildings)
    {
        buildingsJson.push_back({{"id", b.GetId()}, {"height_m", b.GetHeight()}});
    }
    json result = {
        {"format", "vtopa-result/1"},
        {"ns3_version", VTOPA_NS3_VERSION},
        {"spec", spec.specPath},
        {"scene", spec.sceneSource},
        {"scene_name", spec.sceneName},
        {"run", spec.run},
        {"seed", spec.seed},
        {"duration_s", spec.durationS},
        {"warmup_s", spec.warmupS},
        {"uav", {spec.uav.x, spec.uav.y, spec.uav.z}},
        {"phy", phyJson},
        {"propagation",
         {{"model", "ns3::ObstacleAwarePropagationLossModel"},
          {"los_model", "ns3::ItuR1411LosPropagationLossModel"},
          {"nlos_model", "ns3::ItuR1411NlosOverRooftopPropagationLossModel"},
          {"frequency_hz", firstLoss->GetFrequency()},
          {"rooftop_level_m", Round(itu.rooftopLevelM)},
          {"street_width_m", Round(itu.streetWidthM)},
          {"building_separation_m", Round(itu.buildingSeparationM)},
          {"street_orientation_deg", Round(itu.streetOrientationDeg)},
          {"buildings_extend_m", Round(itu.buildingsExtendM)},
          {"environment", radio.environment},
          {"city_size", radio.citySize},
          {"buildings", buildingsJson}}},
        {"queues", queuesJson},
        {"measurement",
         {{"window_s", {spec.warmupS, spec.durationS}},
          {"throughput", "payload bytes received by the UAV in the window"},
          {"delay", "over packets received in the window"},
          {"lost_packets", "packets discarded in the window: queue_drops + mac_drops + arp_drops"}}},
        {"aggregate", MeasurementJson(all, totalOffered, window)},
        {"ues", ues},
        {"idle_ues", idle},
        {"events", events},
        {"los_decisions", losDecisions},
        {"simulation_seconds", Round(runSeconds, 3)},
    };
    if (spec.multiUav)
    {
        json uavsJson = json::array();
        for (std::size_t k = 0; k < nUavs; ++k)
        {
            const Vector& p = spec.uavs[k].position;
            json u = {
                {"index", k},
                {"position", {p.x, p.y, p.z}},
                {"ssid", vtopa::UavSsid(k).PeekString()},
            };
            u.update(ChannelJson(uavDevices.Get(k)));
            u.update(json{
                {"propagation_frequency_hz", net->GetUavLossModel(k)->GetFrequency()},
                {"assigned_ues", assignedIds[k]},
                {"associated_ues", associatedIds[k]},
                {"served_ues", CountServed(receivedByUav[k])},
                {"aggregate", MeasurementJson(byUav[k], offeredByUav[k], window)},
            });
            uavsJson.push_back(u);
        }
        result["uavs"] = uavsJson;
        result["association"] = {
            {"rule", spec.association},
            {"co_channel", spec.coChannel},
            {"assigned_uav",
             spec.association == "strongest"
                 ? "the UAV the UE receives strongest (the loss model of the UAV's channel; ties: "
                   "the lowest index)"
                 : "the UAV whose uavs[k].ues names the UE"},
            {"uav", "the UAV ns-3's StaWifiMac is associated with at the end of the run (by "
                    "BSSID), null if none"},
            {"served", "received at least 10 % of min(its demand, what the best-off other UE "
                       "assigned to its UAV received) in the window; alone on its UAV, of its "
                       "demand"},
        };
    }
    Simulator::Destroy();
    result["wall_seconds"] = Round(
        std::chrono::duration<double>(std::chrono::steady_clock::now() - wallStart).count(), 3);
    return result;
}

} // namespace

int
main(int argc, char* argv[])
{
    std::string specPath;
    std::string resultPath;
    CommandLine cmd(__FILE__);
    cmd.Usage("Simulate one UAV position of a VTOPA run spec (vtopa-run/1) and write a run "
              "result (vtopa-result/1).");
    cmd.AddValue("spec", "the run spec file (vtopa-run/1)", specPath);
    cmd.AddValue("result", "where to write the run result (vtopa-result/1)", resultPath);
    cmd.Parse(argc, argv);
    if (specPath.empty() || resultPath.empty())
    {
        std::cerr << "vtopa-scenario: error: both --spec=FILE and --result=FILE are required\n";
        return 2;
    }
    vtopa::RunSpec spec;
    try
    {
        spec = vtopa::LoadRunSpec(specPath);
    }
    catch (const vtopa::SpecError& e)
    {
        std::cerr << "vtopa-scenario: error: " << vtopa::InputSchema::Printable(e.what()) << "\n";
        return 2;
    }
    catch (const std::bad_alloc&)
    {
        std::cerr << "vtopa-scenario: error: " << specPath
                  << ": too large to read in the memory allowed (docs/limits.md)\n";
        return 2;
    }
    try
    {
        WriteAtomically(resultPath, Run(spec));
    }
    catch (const std::exception& e)
    {
        std::cerr << "vtopa-scenario: error: " << e.what() << "\n";
        return 1;
    }
    return 0;
}
