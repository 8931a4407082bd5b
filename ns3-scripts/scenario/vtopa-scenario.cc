/*
 * SPDX-License-Identifier: GPL-2.0-only
 *
 * One VTOPA simulation run: a UAV as an 802.11ac access point receiving UDP
 * CBR uplink from every UE with a demand, each link LoS or NLoS by the
 * scene's buildings (ObstacleAwarePropagationLossModel), measured with
 * FlowMonitor after the warm-up.
 *
 *   vtopa-scenario --spec=SPEC.json --result=RESULT.json
 *
 * Exit status: 0 on success, 2 when the spec is invalid (the message names
 * the file and the field), 1 on any other failure.
 */
#include "../model/obstacle-aware-propagation-loss-model.h"
#include "itu-parameters.h"
#include "run-spec.h"

#include "ns3/applications-module.h"
#include "ns3/core-module.h"
#include "ns3/flow-monitor-module.h"
#include "ns3/internet-module.h"
#include "ns3/mobility-module.h"
#include "ns3/network-module.h"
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

json
Run(const vtopa::RunSpec& spec)
{
    auto wallStart = std::chrono::steady_clock::now();
    const vtopa::RadioSpec& radio = spec.radio;
    RngSeedManager::SetSeed(spec.seed);
    RngSeedManager::SetRun(spec.run);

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

    Ptr<ObstacleAwarePropagationLossModel> loss = CreateObject<ObstacleAwarePropagationLossModel>();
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

    Ptr<YansWifiChannel> channel = CreateObject<YansWifiChannel>();
    channel->SetPropagationDelayModel(CreateObject<ConstantSpeedPropagationDelayModel>());
    channel->SetPropagationLossModel(loss);

    // Nodes: 0 = the UAV (AP), then one STA per UE with a demand.
    NodeContainer uav;
    uav.Create(1);
    NodeContainer stas;
    stas.Create(active.size());

    MobilityHelper mobility;
    mobility.SetMobilityModel("ns3::ConstantPositionMobilityModel");
    mobility.Install(uav);
    mobility.Install(stas);
    uav.Get(0)->GetObject<MobilityModel>()->SetPosition(spec.uav);
    for (size_t i = 0; i < active.size(); ++i)
    {
        stas.Get(i)->GetObject<MobilityModel>()->SetPosition(active[i]->position);
    }

    // 802.11ac, channel 50 = 160 MHz at 5250 MHz (ChannelSettings: since
    // ns-3.36 ChannelNumber/ChannelWidth alone are ignored).
    YansWifiPhyHelper phy;
    phy.SetChannel(channel);
    std::string channelSettings = "{" + std::to_string(radio.channelNumber) + ", " +
                                  std::to_string(radio.channelWidthMhz) + ", BAND_5GHZ, 0}";
    phy.Set("ChannelSettings", StringValue(channelSettings));
    phy.Set("TxPowerStart", DoubleValue(radio.txPowerDbm));
    phy.Set("TxPowerEnd", DoubleValue(radio.txPowerDbm));
    phy.Set("TxGain", DoubleValue(radio.txGainDbi));
    phy.Set("RxGain", DoubleValue(radio.rxGainDbi));
    phy.Set("RxNoiseFigure", DoubleValue(radio.rxNoiseFigureDb));

    WifiHelper wifi;
    wifi.SetStandard(WIFI_STANDARD_80211ac);
    wifi.SetRemoteStationManager(radio.stationManager);
    wifi.ConfigHtOptions("ShortGuardIntervalSupported", BooleanValue(radio.guardIntervalNs == 400));

    WifiMacHelper mac;
    Ssid ssid("vtopa");
    mac.SetType("ns3::StaWifiMac", "Ssid", SsidValue(ssid), "ActiveProbing", BooleanValue(false));
    NetDeviceContainer staDevices = wifi.Install(phy, mac, stas);
    mac.SetType("ns3::ApWifiMac", "Ssid", SsidValue(ssid));
    NetDeviceContainer uavDevice = wifi.Install(phy, mac, uav);
    int64_t stream = 1;
    stream += wifi.AssignStreams(uavDevice, stream);
    stream += wifi.AssignStreams(staDevices, stream);

    InternetStackHelper internet;
    internet.Install(uav);
    internet.Install(stas);
    Ipv4AddressHelper addresses("10.1.0.0", "255.255.0.0");
    Ipv4InterfaceContainer uavIf = addresses.Assign(uavDevice);
    Ipv4InterfaceContainer staIf = addresses.Assign(staDevices);
    Ipv4Address uavAddress = uavIf.GetAddress(0);

    // UDP CBR uplink: each UE sends packetSize-byte datagrams at its demand.
    Ptr<UniformRandomVariable> jitter = CreateObject<UniformRandomVariable>();
    jitter->SetStream(stream++);
    const double stopApps = spec.durationS;
    std::map<Ipv4Address, size_t> byAddress;
    for (size_t i = 0; i < active.size(); ++i)
    {
        uint16_t port = static_cast<uint16_t>(9000 + i);
        PacketSinkHelper sink("ns3::UdpSocketFactory", InetSocketAddress(Ipv4Address::GetAny(), port));
        ApplicationContainer sinkApp = sink.Install(uav.Get(0));
        sinkApp.Start(Seconds(0.0));

        double interval = radio.packetSizeBytes * 8.0 / (active[i]->demandMbps * 1e6);
        UdpClientHelper client(uavAddress, port);
        client.SetAttribute("MaxPackets", UintegerValue(std::numeric_limits<uint32_t>::max()));
        client.SetAttribute("Interval", TimeValue(Seconds(interval)));
        client.SetAttribute("PacketSize", UintegerValue(radio.packetSizeBytes));
        ApplicationContainer app = client.Install(stas.Get(i));
        app.Start(Seconds(jitter->GetValue(0.1, 0.2)));
        app.Stop(Seconds(stopApps));
        byAddress[staIf.GetAddress(i)] = i;
    }

    std::vector<McsCounter> mcs(active.size());
    for (size_t i = 0; i < active.size(); ++i)
    {
        mcs[i].windowStart = spec.warmupS;
        Ptr<WifiNetDevice> dev = DynamicCast<WifiNetDevice>(staDevices.Get(i));
        dev->GetPhy()->TraceConnectWithoutContext("MonitorSnifferTx",
                                                  MakeBoundCallback(&CountTxMcs, &mcs[i]));
    }

    // Packets sent in [warm-up, duration] are measured; the drain lets the
    // last of them arrive.
    const double drain = 0.5;
    FlowMonitorHelper flowHelper;
    Ptr<FlowMonitor> monitor = flowHelper.InstallAll();
    monitor->Start(Seconds(spec.warmupS));
    monitor->Stop(Seconds(spec.durationS + drain));
    Simulator::Stop(Seconds(spec.durationS + drain));

    auto runStart = std::chrono::steady_clock::now();
    Simulator::Run();
    double runSeconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - runStart).count();
    uint64_t events = Simulator::GetEventCount();

    // The PHY as it really operates, read back from the device.
    Ptr<WifiNetDevice> apDev = DynamicCast<WifiNetDevice>(uavDevice.Get(0));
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

    monitor->CheckForLostPackets();
    auto classifier = DynamicCast<Ipv4FlowClassifier>(flowHelper.GetClassifier());
    std::vector<FlowMonitor::FlowStats> flows(active.size());
    for (const auto& [flowId, st] : monitor->GetFlowStats())
    {
        Ipv4FlowClassifier::FiveTuple t = classifier->FindFlow(flowId);
        auto it = byAddress.find(t.sourceAddress);
        if (it != byAddress.end() && t.destinationAddress == uavAddress)
        {
            flows[it->second] = st;
        }
    }

    const double window = spec.durationS - spec.warmupS;
    const double payloadBits = radio.packetSizeBytes * 8.0;
    Ptr<MobilityModel> uavMob = uav.Get(0)->GetObject<MobilityModel>();
    json ues = json::array();
    double totalThroughput = 0.0;
    double totalOffered = 0.0;
    double delaySumS = 0.0;
    uint64_t totalRx = 0;
    uint64_t totalTx = 0;
    for (size_t i = 0; i < active.size(); ++i)
    {
        const FlowMonitor::FlowStats& st = flows[i];
        Ptr<MobilityModel> ueMob = stas.Get(i)->GetObject<MobilityModel>();
        // Uplink: the UE transmits (ns-3 passes the sender first; it matters for
        // ItuR1411NlosOverRooftop when the UAV is below the rooftop level).
        double pathLoss = loss->GetLoss(ueMob, uavMob);
        double rxPower = radio.txPowerDbm + radio.txGainDbi + radio.rxGainDbi - pathLoss;
        double throughput = st.rxPackets * payloadBits / window / 1e6;
        double meanDelayMs = st.rxPackets ? st.delaySum.GetSeconds() / st.rxPackets * 1e3 : 0.0;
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
        ues.push_back({
            {"id", active[i]->id},
            {"position", {p.x, p.y, p.z}},
            {"los", loss->IsLineOfSight(uavMob, ueMob)},
            {"distance_m", Round(uavMob->GetDistanceFrom(ueMob), 4)},
            {"offered_mbps", active[i]->demandMbps},
            {"throughput_mbps", Round(throughput)},
            {"mean_delay_ms", Round(meanDelayMs)},
            {"tx_packets", st.txPackets},
            {"rx_packets", st.rxPackets},
            {"lost_packets", st.txPackets - st.rxPackets},
            {"path_loss_db", Round(pathLoss, 4)},
            {"rx_power_dbm", Round(rxPower, 4)},
            {"snr_db", Round(rxPower - noiseDbm, 4)},
            {"mcs", mostUsedMcs >= 0 ? json(mostUsedMcs) : json(nullptr)},
        });
        totalThroughput += throughput;
        totalOffered += active[i]->demandMbps;
        delaySumS += st.delaySum.GetSeconds();
        totalRx += st.rxPackets;
        totalTx += st.txPackets;
    }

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
          {"frequency_hz", loss->GetFrequency()},
          {"rooftop_level_m", Round(itu.rooftopLevelM)},
          {"street_width_m", Round(itu.streetWidthM)},
          {"building_separation_m", Round(itu.buildingSeparationM)},
          {"street_orientation_deg", Round(itu.streetOrientationDeg)},
          {"buildings_extend_m", Round(itu.buildingsExtendM)},
          {"environment", radio.environment},
          {"city_size", radio.citySize},
          {"buildings", buildingsJson}}},
        {"aggregate",
         {{"throughput_mbps", Round(totalThroughput)},
          {"offered_mbps", Round(totalOffered)},
          {"mean_delay_ms", totalRx ? Round(delaySumS / totalRx * 1e3) : 0.0},
          {"tx_packets", totalTx},
          {"rx_packets", totalRx},
          {"lost_packets", totalTx - totalRx}}},
        {"ues", ues},
        {"idle_ues", idle},
        {"events", events},
        {"los_decisions", loss->GetDecisionCount()},
        {"simulation_seconds", Round(runSeconds, 3)},
    };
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
        std::cerr << "vtopa-scenario: error: " << e.what() << "\n";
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
