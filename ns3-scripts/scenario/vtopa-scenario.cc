/*
 * SPDX-License-Identifier: GPL-2.0-only
 *
 * One VTOPA simulation run: one UAV, or several (each on its own channel and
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

/// MCS use of one UE's data frames during the measurement window.
struct McsCounter
{
    double windowStart = 0.0;
    std::map<uint8_t, uint64_t> counts;
};

void
CountTxMcs(McsCounter* counter,
           Ptr<const Packet> /* packet */,
           uint16_t /* channelFreqMhz */,
           WifiTxVector txVector,
           MpduInfo /* aMpdu */,
           uint16_t /* staId */)
{
    if (Simulator::Now().GetSeconds() < counter->windowStart)
    {
        return;
    }
    WifiMode mode = txVector.GetMode();
    if (mode.GetModulationClass() == WIFI_MOD_CLASS_VHT)
    {
        counter->counts[mode.GetMcsValue()]++;
    }
}

/// A UE counts as served when it receives this share of its demand (harness/aggregate.py).
const double kServedFraction = 0.1;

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

/**
 * Installs the traffic control ns-3.37's Ipv4AddressHelper would
 * (TrafficControlHelper::Default: an mq root with one FqCoDelQueueDisc per
 * device queue, or a single FqCoDel), with the spec's FqCoDel size. Done
 * before the addresses are assigned, so that the helper keeps it.
 */
void
InstallQueueDiscs(const NetDeviceContainer& devices, uint32_t maxPackets)
{
    QueueSizeValue size(QueueSize(QueueSizeUnit::PACKETS, maxPackets));
    for (auto it = devices.Begin(); it != devices.End(); ++it)
    {
        Ptr<NetDeviceQueueInterface> ndqi = (*it)->GetObject<NetDeviceQueueInterface>();
        std::size_t nTxQueues = ndqi ? ndqi->GetNTxQueues() : 1;
        TrafficControlHelper tch;
        if (nTxQueues == 1)
        {
            tch.SetRootQueueDisc("ns3::FqCoDelQueueDisc", "MaxSize", size);
        }
        else
        {
            uint16_t handle = tch.SetRootQueueDisc("ns3::MqQueueDisc");
            TrafficControlHelper::ClassIdList cls =
                tch.AddQueueDiscClasses(handle, nTxQueues, "ns3::QueueDiscClass");
            tch.AddChildQueueDiscs(handle, cls, "ns3::FqCoDelQueueDisc", "MaxSize", size);
        }
        tch.Install(*it);
    }
}

/// Sizes the four EDCA queues (WifiMacQueue) of every device.
void
ConfigureMacQueues(const NetDeviceContainer& devices, uint32_t maxPackets, double maxDelayMs)
{
    for (auto it = devices.Begin(); it != devices.End(); ++it)
    {
        Ptr<WifiMac> mac = DynamicCast<WifiNetDevice>(*it)->GetMac();
        for (AcIndex ac : {AC_BE, AC_BK, AC_VI, AC_VO})
        {
            Ptr<WifiMacQueue> queue = mac->GetTxopQueue(ac);
            queue->SetMaxSize(QueueSize(QueueSizeUnit::PACKETS, maxPackets));
            queue->SetMaxDelay(MicroSeconds(std::llround(maxDelayMs * 1e3)));
        }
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

/// Follows UE \p ue's datagrams from its node's IP layer to \p sink or a drop.
void
ConnectLedger(vtopa::TrafficLedger* ledger, std::size_t ue, Ptr<NetDevice> device, Ptr<Application> sink)
{
    Ptr<Node> node = device->GetNode();
    Ptr<Ipv4L3Protocol> ip = node->GetObject<Ipv4L3Protocol>();
    ip->TraceConnectWithoutContext(
        "SendOutgoing", MakeCallback(&vtopa::TrafficLedger::NotifySent, ledger).Bind(ue));
    sink->TraceConnectWithoutContext(
        "Rx", MakeCallback(&vtopa::TrafficLedger::NotifyReceived, ledger).Bind(ue));

    // Child queue discs report their drops through the root's "Drop".
    Ptr<QueueDisc> root = node->GetObject<TrafficControlLayer>()->GetRootQueueDiscOnDevice(device);
    root->TraceConnectWithoutContext(
        "Drop", MakeCallback(&vtopa::TrafficLedger::NotifyQueueDiscDrop, ledger));

    Ptr<WifiMac> mac = DynamicCast<WifiNetDevice>(device)->GetMac();
    mac->TraceConnectWithoutContext("DroppedMpdu",
                                    MakeCallback(&vtopa::TrafficLedger::NotifyMpduDrop, ledger));
    mac->TraceConnectWithoutContext("MacTxDrop",
                                    MakeCallback(&vtopa::TrafficLedger::NotifyMacTxDrop, ledger));

    // A UE that never associates never resolves the UAV's address: ARP
    // drops what waits for it.
    node->GetObject<ArpL3Protocol>()->TraceConnectWithoutContext(
        "Drop", MakeCallback(&vtopa::TrafficLedger::NotifyArpDrop, ledger));
    int32_t ifIndex = ip->GetInterfaceForDevice(device);
    ip->GetInterface(ifIndex)->GetArpCache()->TraceConnectWithoutContext(
        "Drop", MakeCallback(&vtopa::TrafficLedger::NotifyArpDrop, ledger));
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

/// The obstacle-aware loss model of every link, at the centre of one channel.
Ptr<ObstacleAwarePropagationLossModel>
MakeLossModel(const vtopa::RunSpec& spec, const vtopa::ItuParameters& itu, uint16_t centreMhz)
{
    const vtopa::RadioSpec& radio = spec.radio;
    Ptr<ObstacleAwarePropagationLossModel> loss = CreateObject<ObstacleAwarePropagationLossModel>();
    // The links' loss at the frequency the PHY really uses.
    loss->SetAttribute("Frequency", DoubleValue(centreMhz * 1e6));
    loss->SetAttribute("RooftopLevel", DoubleValue(itu.rooftopLevelM));
    loss->SetAttribute("StreetsWidth", DoubleValue(itu.streetWidthM));
    loss->SetAttribute("BuildingSeparation", DoubleValue(itu.buildingSeparationM));
    loss->SetAttribute("StreetsOrientation", DoubleValue(itu.streetOrientationDeg));
    loss->SetAttribute("BuildingsExtend", DoubleValue(itu.buildingsExtendM));
    loss->SetAttribute("Environment", StringValue(radio.environment));
    loss->SetAttribute("CitySize", StringValue(radio.citySize));
    for (const auto& b : spec.buildings)
    {
        loss->AddBuilding(b);
    }
    return loss;
}

/// The PHY of a device on \p channelNumber, attached to \p channel.
YansWifiPhyHelper
MakePhy(const vtopa::RadioSpec& radio, Ptr<YansWifiChannel> channel, uint16_t channelNumber)
{
    // 802.11ac, e.g. channel 50 = 160 MHz at 5250 MHz (ChannelSettings: since
    // ns-3.36 ChannelNumber/ChannelWidth alone are ignored).
    YansWifiPhyHelper phy;
    phy.SetChannel(channel);
    std::string channelSettings = "{" + std::to_string(channelNumber) + ", " +
                                  std::to_string(radio.channelWidthMhz) + ", BAND_5GHZ, 0}";
    phy.Set("ChannelSettings", StringValue(channelSettings));
    phy.Set("TxPowerStart", DoubleValue(radio.txPowerDbm));
    phy.Set("TxPowerEnd", DoubleValue(radio.txPowerDbm));
    phy.Set("TxGain", DoubleValue(radio.txGainDbi));
    phy.Set("RxGain", DoubleValue(radio.rxGainDbi));
    phy.Set("RxNoiseFigure", DoubleValue(radio.rxNoiseFigureDb));
    return phy;
}

/// UAV \p k's SSID: "vtopa" for the first (as with one UAV), then "vtopa-1", ...
Ssid
UavSsid(std::size_t k)
{
    return Ssid(k == 0 ? std::string("vtopa") : "vtopa-" + std::to_string(k));
}

/// The UAV a UE receives strongest (the loss model of the UAV's channel; ties: the lowest index).
std::size_t
StrongestUav(const vtopa::RunSpec& spec,
             const std::vector<Ptr<ObstacleAwarePropagationLossModel>>& uavLoss,
             const NodeContainer& uavs,
             Ptr<MobilityModel> ueMob)
{
    std::size_t best = 0;
    double bestLoss = std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < spec.uavs.size(); ++k)
    {
        // Uplink: the UE transmits (as the link's loss below).
        double l = uavLoss[k]->GetLoss(ueMob, uavs.Get(k)->GetObject<MobilityModel>());
        if (l < bestLoss)
        {
            bestLoss = l;
            best = k;
        }
    }
    return best;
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
    RngSeedManager::SetSeed(spec.seed);
    RngSeedManager::SetRun(spec.run);
    const std::size_t nUavs = spec.uavs.size();

    std::vector<const vtopa::UeSpec*> active;
    std::vector<std::string> idle;
    for (const auto& ue : spec.ues)
    {
        if (ue.demandMbps > 0)
        {
            active.push_back(&ue);
        }
        else
        {
            idle.push_back(ue.id);
        }
    }

    // Propagation: ITU-R P.1411 LoS / NLoS by the buildings.
    vtopa::ItuParameters itu = vtopa::DeriveItuParameters(spec.buildings);
    itu.rooftopLevelM = radio.rooftopLevelM.value_or(itu.rooftopLevelM);
    itu.streetWidthM = radio.streetWidthM.value_or(itu.streetWidthM);
    itu.buildingSeparationM = radio.buildingSeparationM.value_or(itu.buildingSeparationM);
    itu.streetOrientationDeg = radio.streetOrientationDeg.value_or(itu.streetOrientationDeg);
    itu.buildingsExtendM = radio.buildingsExtendM.value_or(itu.buildingsExtendM);

    // One YansWifiChannel per channel number, its loss model at that channel's
    // centre. ns-3.37's YansWifiChannel::Send delivers a frame only to PHYs on
    // the sender's channel number (no adjacent-channel interference), so UAVs
    // on different channels never hear each other; UAVs sharing a channel
    // (co_channel) share its YansWifiChannel: their BSSs contend and collide.
    std::map<uint16_t, Ptr<YansWifiChannel>> channels;
    std::map<uint16_t, Ptr<ObstacleAwarePropagationLossModel>> losses;
    std::vector<Ptr<ObstacleAwarePropagationLossModel>> uavLoss;
    for (const auto& u : spec.uavs)
    {
        if (!channels.count(u.channelNumber))
        {
            losses[u.channelNumber] = MakeLossModel(spec, itu, u.centreFrequencyMhz);
            Ptr<YansWifiChannel> channel = CreateObject<YansWifiChannel>();
            channel->SetPropagationDelayModel(CreateObject<ConstantSpeedPropagationDelayModel>());
            channel->SetPropagationLossModel(losses[u.channelNumber]);
            channels[u.channelNumber] = channel;
        }
        uavLoss.push_back(losses[u.channelNumber]);
    }

    // Nodes: 0 .. K-1 = the UAVs (APs), then one STA per UE with a demand.
    NodeContainer uav;
    uav.Create(nUavs);
    NodeContainer stas;
    stas.Create(active.size());

    MobilityHelper mobility;
    mobility.SetMobilityModel("ns3::ConstantPositionMobilityModel");
    mobility.Install(uav);
    mobility.Install(stas);
    for (std::size_t k = 0; k < nUavs; ++k)
    {
        uav.Get(k)->GetObject<MobilityModel>()->SetPosition(spec.uavs[k].position);
    }
    for (size_t i = 0; i < active.size(); ++i)
    {
        stas.Get(i)->GetObject<MobilityModel>()->SetPosition(active[i]->position);
    }

    // Each UE's UAV: the spec's assignment, or the strongest.
    std::vector<std::size_t> ueUav(active.size());
    for (size_t i = 0; i < active.size(); ++i)
    {
        ueUav[i] = active[i]->uav >= 0
                       ? static_cast<std::size_t>(active[i]->uav)
                       : StrongestUav(spec, uavLoss, uav, stas.Get(i)->GetObject<MobilityModel>());
        NS_LOG_INFO(active[i]->id << " -> UAV " << ueUav[i] << " (channel "
                                  << spec.uavs[ueUav[i]].channelNumber << ", " << spec.association
                                  << ")");
    }

    WifiHelper wifi;
    wifi.SetStandard(WIFI_STANDARD_80211ac);
    wifi.SetRemoteStationManager(radio.stationManager);
    wifi.ConfigHtOptions("ShortGuardIntervalSupported", BooleanValue(radio.guardIntervalNs == 400));

    // The STAs of each UAV on its channel and SSID (UAV by UAV, in UE order);
    // then the APs.
    WifiMacHelper mac;
    std::vector<Ptr<NetDevice>> staDevice(active.size());
    for (std::size_t k = 0; k < nUavs; ++k)
    {
        NodeContainer group;
        std::vector<std::size_t> members;
        for (size_t i = 0; i < active.size(); ++i)
        {
            if (ueUav[i] == k)
            {
                group.Add(stas.Get(i));
                members.push_back(i);
            }
        }
        if (members.empty())
        {
            continue;
        }
        const uint16_t ch = spec.uavs[k].channelNumber;
        YansWifiPhyHelper phy = MakePhy(radio, channels[ch], ch);
        mac.SetType("ns3::StaWifiMac", "Ssid", SsidValue(UavSsid(k)), "ActiveProbing",
                    BooleanValue(false));
        NetDeviceContainer devices = wifi.Install(phy, mac, group);
        for (std::size_t j = 0; j < members.size(); ++j)
        {
            staDevice[members[j]] = devices.Get(j);
        }
    }
    NetDeviceContainer staDevices;
    for (const auto& d : staDevice)
    {
        staDevices.Add(d);
    }
    NetDeviceContainer uavDevices;
    for (std::size_t k = 0; k < nUavs; ++k)
    {
        const uint16_t ch = spec.uavs[k].channelNumber;
        YansWifiPhyHelper phy = MakePhy(radio, channels[ch], ch);
        mac.SetType("ns3::ApWifiMac", "Ssid", SsidValue(UavSsid(k)));
        uavDevices.Add(wifi.Install(phy, mac, uav.Get(k)));
    }
    int64_t stream = 1;
    stream += wifi.AssignStreams(uavDevices, stream);
    stream += wifi.AssignStreams(staDevices, stream);

    ConfigureMacQueues(uavDevices, radio.macQueueMaxPackets, radio.macQueueMaxDelayMs);
    ConfigureMacQueues(staDevices, radio.macQueueMaxPackets, radio.macQueueMaxDelayMs);

    InternetStackHelper internet;
    internet.Install(uav);
    internet.Install(stas);
    InstallQueueDiscs(uavDevices, radio.tcQueueMaxPackets);
    InstallQueueDiscs(staDevices, radio.tcQueueMaxPackets);
    // One subnet: a UE's ARP requests reach only its own BSS, so it resolves its UAV alone.
    Ipv4AddressHelper addresses("10.1.0.0", "255.255.0.0");
    Ipv4InterfaceContainer uavIf = addresses.Assign(uavDevices);
    Ipv4InterfaceContainer staIf = addresses.Assign(staDevices);

    // UDP CBR uplink: each UE sends packetSize-byte datagrams at its demand.
    Ptr<UniformRandomVariable> jitter = CreateObject<UniformRandomVariable>();
    jitter->SetStream(stream++);
    const double stopApps = spec.durationS;
    vtopa::TrafficLedger ledger(active.size(), Seconds(spec.warmupS), Seconds(spec.durationS));
    for (size_t i = 0; i < active.size(); ++i)
    {
        // One sink (port) per UE, at its UAV, so that what it receives is that UE's.
        uint16_t port = static_cast<uint16_t>(9000 + i);
        PacketSinkHelper sink("ns3::UdpSocketFactory", InetSocketAddress(Ipv4Address::GetAny(), port));
        ApplicationContainer sinkApp = sink.Install(uav.Get(ueUav[i]));
        sinkApp.Start(Seconds(0.0));
        ConnectLedger(&ledger, i, staDevices.Get(i), sinkApp.Get(0));

        double interval = radio.packetSizeBytes * 8.0 / (active[i]->demandMbps * 1e6);
        UdpClientHelper client(uavIf.GetAddress(ueUav[i]), port);
        client.SetAttribute("MaxPackets", UintegerValue(std::numeric_limits<uint32_t>::max()));
        client.SetAttribute("Interval", TimeValue(Seconds(interval)));
        client.SetAttribute("PacketSize", UintegerValue(radio.packetSizeBytes));
        ApplicationContainer app = client.Install(stas.Get(i));
        app.Start(Seconds(jitter->GetValue(0.1, 0.2)));
        app.Stop(Seconds(stopApps));
    }

    std::vector<McsCounter> mcs(active.size());
    for (size_t i = 0; i < active.size(); ++i)
    {
        mcs[i].windowStart = spec.warmupS;
        Ptr<WifiNetDevice> dev = DynamicCast<WifiNetDevice>(staDevices.Get(i));
        dev->GetPhy()->TraceConnectWithoutContext("MonitorSnifferTx",
                                                  MakeBoundCallback(&CountTxMcs, &mcs[i]));
    }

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
    const double widthMhz = apPhy->GetChannelWidth();
    const double noiseDbm = -174.0 + 10.0 * std::log10(widthMhz * 1e6) + radio.rxNoiseFigureDb;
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
    std::vector<uint64_t> servedByUav(nUavs, 0);
    double totalOffered = 0.0;
    for (size_t i = 0; i < active.size(); ++i)
    {
        const std::size_t k = ueUav[i];
        Ptr<ObstacleAwarePropagationLossModel> loss = uavLoss[k];
        Ptr<MobilityModel> uavMob = uav.Get(k)->GetObject<MobilityModel>();
        Ptr<MobilityModel> ueMob = stas.Get(i)->GetObject<MobilityModel>();
        // Uplink: the UE transmits (ns-3 passes the sender first; it matters for
        // ItuR1411NlosOverRooftop when the UAV is below the rooftop level).
        double pathLoss = loss->GetLoss(ueMob, uavMob);
        double rxPower = radio.txPowerDbm + radio.txGainDbi + radio.rxGainDbi - pathLoss;
        int mostUsedMcs = -1;
        uint64_t mostUsed = 0;
        for (const auto& [value, count] : mcs[i].counts)
        {
            if (count > mostUsed)
            {
                mostUsed = count;
                mostUsedMcs = value;
            }
        }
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
            servedByUav[k] += got >= kServedFraction * active[i]->demandMbps * (1 - 1e-9) ? 1 : 0;
        }
        ues.push_back(ue);
        all.push_back(&ledger.Get(i));
        byUav[k].push_back(&ledger.Get(i));
        offeredByUav[k] += active[i]->demandMbps;
        totalOffered += active[i]->demandMbps;
    }

    uint64_t losDecisions = 0;
    for (const auto& [ch, loss] : losses)
    {
        losDecisions += loss->GetDecisionCount();
    }
    Ptr<ObstacleAwarePropagationLossModel> firstLoss = uavLoss[0];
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
                {"ssid", UavSsid(k).PeekString()},
            };
            u.update(ChannelJson(uavDevices.Get(k)));
            u.update(json{
                {"propagation_frequency_hz", uavLoss[k]->GetFrequency()},
                {"assigned_ues", assignedIds[k]},
                {"associated_ues", associatedIds[k]},
                {"served_ues", servedByUav[k]},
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
            {"served", "received at least 10 % of its demand in the window"},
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
