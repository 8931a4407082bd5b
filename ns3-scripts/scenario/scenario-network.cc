/*
 * SPDX-License-Identifier: GPL-2.0-only
 */
#include "scenario-network.h"

#include "ns3/applications-module.h"
#include "ns3/core-module.h"
#include "ns3/internet-module.h"
#include "ns3/mobility-module.h"
#include "ns3/network-module.h"
#include "ns3/traffic-control-module.h"
#include "ns3/wifi-module.h"

#include <cmath>
#include <limits>
#include <numeric>

namespace ns3
{

NS_LOG_COMPONENT_DEFINE("VtopaScenarioNetwork");

namespace vtopa
{

NS_OBJECT_ENSURE_REGISTERED(ScenarioNetwork);

namespace
{

/// A UdpClient Interval long enough that a UE sends nothing more in any run (s).
const double kSilentIntervalS = 1e7;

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

/// Follows UE \p ue's datagrams from its node's IP layer to \p sink or a drop.
void
ConnectLedger(TrafficLedger* ledger, std::size_t ue, Ptr<NetDevice> device, Ptr<Application> sink)
{
    Ptr<Node> node = device->GetNode();
    Ptr<Ipv4L3Protocol> ip = node->GetObject<Ipv4L3Protocol>();
    ip->TraceConnectWithoutContext("SendOutgoing",
                                   MakeCallback(&TrafficLedger::NotifySent, ledger).Bind(ue));
    sink->TraceConnectWithoutContext("Rx",
                                     MakeCallback(&TrafficLedger::NotifyReceived, ledger).Bind(ue));

    // Child queue discs report their drops through the root's "Drop".
    Ptr<QueueDisc> root = node->GetObject<TrafficControlLayer>()->GetRootQueueDiscOnDevice(device);
    root->TraceConnectWithoutContext("Drop",
                                     MakeCallback(&TrafficLedger::NotifyQueueDiscDrop, ledger));

    Ptr<WifiMac> mac = DynamicCast<WifiNetDevice>(device)->GetMac();
    mac->TraceConnectWithoutContext("DroppedMpdu",
                                    MakeCallback(&TrafficLedger::NotifyMpduDrop, ledger));
    mac->TraceConnectWithoutContext("MacTxDrop",
                                    MakeCallback(&TrafficLedger::NotifyMacTxDrop, ledger));

    // A UE that never associates never resolves the UAV's address: ARP
    // drops what waits for it.
    node->GetObject<ArpL3Protocol>()->TraceConnectWithoutContext(
        "Drop",
        MakeCallback(&TrafficLedger::NotifyArpDrop, ledger));
    int32_t ifIndex = ip->GetInterfaceForDevice(device);
    ip->GetInterface(ifIndex)->GetArpCache()->TraceConnectWithoutContext(
        "Drop",
        MakeCallback(&TrafficLedger::NotifyArpDrop, ledger));
}

/// The obstacle-aware loss model of every link, at the centre of one channel.
Ptr<ObstacleAwarePropagationLossModel>
MakeLossModel(const RunSpec& spec, const ItuParameters& itu, uint16_t centreMhz)
{
    const RadioSpec& radio = spec.radio;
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
MakePhy(const RadioSpec& radio, Ptr<YansWifiChannel> channel, uint16_t channelNumber)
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

/// The UAV a UE receives strongest (the loss model of the UAV's channel; ties: the lowest index).
std::size_t
StrongestUav(const RunSpec& spec,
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

/// The most frequent key of \p counts, -1 when empty (ties: the lowest MCS).
int
MostUsed(const std::map<uint8_t, uint64_t>& counts)
{
    int best = -1;
    uint64_t most = 0;
    for (const auto& [value, count] : counts)
    {
        if (count > most)
        {
            most = count;
            best = value;
        }
    }
    return best;
}

} // namespace

Ssid
UavSsid(std::size_t k)
{
    return Ssid(k == 0 ? std::string("vtopa") : "vtopa-" + std::to_string(k));
}

TypeId
ScenarioNetwork::GetTypeId()
{
    static TypeId tid =
        TypeId("ns3::vtopa::ScenarioNetwork")
            .SetParent<Object>()
            .SetGroupName("Vtopa")
            .AddConstructor<ScenarioNetwork>()
            .AddAttribute("MobileNodes",
                          "Give every node a ConstantVelocityMobilityModel (the co-simulation "
                          "moves them) instead of a ConstantPositionMobilityModel (one run of "
                          "vtopa-scenario). Set before Build.",
                          BooleanValue(false),
                          MakeBooleanAccessor(&ScenarioNetwork::m_mobileNodes),
                          MakeBooleanChecker())
            .AddAttribute("AssignStackStreams",
                          "Give the internet stacks' random variables (ARP and ICMPv6 jitter) "
                          "fixed streams after the spec's, so that a run does not depend on the "
                          "simulations run before it in the same process (ns-3.37 cannot reset "
                          "its automatic stream counter). vtopa-scenario, one run per process, "
                          "leaves them automatic. Set before Build.",
                          BooleanValue(false),
                          MakeBooleanAccessor(&ScenarioNetwork::m_assignStackStreams),
                          MakeBooleanChecker());
    return tid;
}

ScenarioNetwork::ScenarioNetwork()
    : m_mobileNodes(false),
      m_assignStackStreams(false)
{
    NS_LOG_FUNCTION(this);
}

ScenarioNetwork::~ScenarioNetwork()
{
    NS_LOG_FUNCTION(this);
}

void
ScenarioNetwork::DoDispose()
{
    m_uavLoss.clear();
    m_losses.clear();
    m_channels.clear();
    m_clients.clear();
    m_ledger.reset();
    Object::DoDispose();
}

void
ScenarioNetwork::BuildFromFile(const std::string& specPath)
{
    Build(LoadRunSpec(specPath));
}

void
ScenarioNetwork::Build(const RunSpec& spec)
{
    NS_LOG_FUNCTION(this << spec.specPath);
    NS_ABORT_MSG_IF(m_built, "ScenarioNetwork::Build: already built");
    m_built = true;
    m_spec = spec;
    const RadioSpec& radio = m_spec.radio;
    RngSeedManager::SetSeed(m_spec.seed);
    RngSeedManager::SetRun(m_spec.run);

    for (const auto& ue : m_spec.ues)
    {
        if (ue.demandMbps > 0)
        {
            m_active.push_back(&ue);
        }
        else
        {
            m_idle.push_back(ue.id);
        }
    }

    // Propagation: ITU-R P.1411 LoS / NLoS by the buildings.
    m_itu = DeriveItuParameters(m_spec.buildings);
    m_itu.rooftopLevelM = radio.rooftopLevelM.value_or(m_itu.rooftopLevelM);
    m_itu.streetWidthM = radio.streetWidthM.value_or(m_itu.streetWidthM);
    m_itu.buildingSeparationM = radio.buildingSeparationM.value_or(m_itu.buildingSeparationM);
    m_itu.streetOrientationDeg = radio.streetOrientationDeg.value_or(m_itu.streetOrientationDeg);
    m_itu.buildingsExtendM = radio.buildingsExtendM.value_or(m_itu.buildingsExtendM);

    // One YansWifiChannel per channel number, its loss model at that channel's
    // centre. ns-3.37's YansWifiChannel::Send delivers a frame only to PHYs on
    // the sender's channel number (no adjacent-channel interference), so UAVs
    // on different channels never hear each other; UAVs sharing a channel
    // (co_channel) share its YansWifiChannel: their BSSs contend and collide.
    for (const auto& u : m_spec.uavs)
    {
        if (!m_channels.count(u.channelNumber))
        {
            m_losses[u.channelNumber] = MakeLossModel(m_spec, m_itu, u.centreFrequencyMhz);
            Ptr<YansWifiChannel> channel = CreateObject<YansWifiChannel>();
            channel->SetPropagationDelayModel(CreateObject<ConstantSpeedPropagationDelayModel>());
            channel->SetPropagationLossModel(m_losses[u.channelNumber]);
            m_channels[u.channelNumber] = channel;
        }
        m_uavLoss.push_back(m_losses[u.channelNumber]);
    }

    // Nodes: 0 .. K-1 = the UAVs (APs), then one STA per UE with a demand.
    const std::size_t nUavs = m_spec.uavs.size();
    m_uav.Create(nUavs);
    m_stas.Create(m_active.size());

    MobilityHelper mobility;
    mobility.SetMobilityModel(m_mobileNodes ? "ns3::ConstantVelocityMobilityModel"
                                            : "ns3::ConstantPositionMobilityModel");
    mobility.Install(m_uav);
    mobility.Install(m_stas);
    for (std::size_t k = 0; k < nUavs; ++k)
    {
        m_uav.Get(k)->GetObject<MobilityModel>()->SetPosition(m_spec.uavs[k].position);
    }
    for (std::size_t i = 0; i < m_active.size(); ++i)
    {
        m_stas.Get(i)->GetObject<MobilityModel>()->SetPosition(m_active[i]->position);
    }

    // Each UE's UAV: the spec's assignment, or the strongest.
    m_ueUav.resize(m_active.size());
    for (std::size_t i = 0; i < m_active.size(); ++i)
    {
        m_ueUav[i] =
            m_active[i]->uav >= 0
                ? static_cast<std::size_t>(m_active[i]->uav)
                : StrongestUav(m_spec, m_uavLoss, m_uav, m_stas.Get(i)->GetObject<MobilityModel>());
        NS_LOG_INFO(m_active[i]->id << " -> UAV " << m_ueUav[i] << " (channel "
                                    << m_spec.uavs[m_ueUav[i]].channelNumber << ", "
                                    << m_spec.association << ")");
    }

    WifiHelper wifi;
    wifi.SetStandard(WIFI_STANDARD_80211ac);
    wifi.SetRemoteStationManager(radio.stationManager);
    wifi.ConfigHtOptions("ShortGuardIntervalSupported", BooleanValue(radio.guardIntervalNs == 400));

    // The STAs of each UAV on its channel and SSID (UAV by UAV, in UE order);
    // then the APs.
    WifiMacHelper mac;
    std::vector<Ptr<NetDevice>> staDevice(m_active.size());
    for (std::size_t k = 0; k < nUavs; ++k)
    {
        NodeContainer group;
        std::vector<std::size_t> members;
        for (std::size_t i = 0; i < m_active.size(); ++i)
        {
            if (m_ueUav[i] == k)
            {
                group.Add(m_stas.Get(i));
                members.push_back(i);
            }
        }
        if (members.empty())
        {
            continue;
        }
        const uint16_t ch = m_spec.uavs[k].channelNumber;
        YansWifiPhyHelper phy = MakePhy(radio, m_channels[ch], ch);
        mac.SetType("ns3::StaWifiMac",
                    "Ssid",
                    SsidValue(UavSsid(k)),
                    "ActiveProbing",
                    BooleanValue(false));
        NetDeviceContainer devices = wifi.Install(phy, mac, group);
        for (std::size_t j = 0; j < members.size(); ++j)
        {
            staDevice[members[j]] = devices.Get(j);
        }
    }
    for (const auto& d : staDevice)
    {
        m_staDevices.Add(d);
    }
    for (std::size_t k = 0; k < nUavs; ++k)
    {
        const uint16_t ch = m_spec.uavs[k].channelNumber;
        YansWifiPhyHelper phy = MakePhy(radio, m_channels[ch], ch);
        mac.SetType("ns3::ApWifiMac", "Ssid", SsidValue(UavSsid(k)));
        m_uavDevices.Add(wifi.Install(phy, mac, m_uav.Get(k)));
    }
    int64_t stream = 1;
    stream += wifi.AssignStreams(m_uavDevices, stream);
    stream += wifi.AssignStreams(m_staDevices, stream);

    ConfigureMacQueues(m_uavDevices, radio.macQueueMaxPackets, radio.macQueueMaxDelayMs);
    ConfigureMacQueues(m_staDevices, radio.macQueueMaxPackets, radio.macQueueMaxDelayMs);

    InternetStackHelper internet;
    internet.Install(m_uav);
    internet.Install(m_stas);
    InstallQueueDiscs(m_uavDevices, radio.tcQueueMaxPackets);
    InstallQueueDiscs(m_staDevices, radio.tcQueueMaxPackets);
    // One subnet: a UE's ARP requests reach only its own BSS, so it resolves its UAV alone.
    Ipv4AddressHelper addresses("10.1.0.0", "255.255.0.0");
    Ipv4InterfaceContainer uavIf = addresses.Assign(m_uavDevices);
    addresses.Assign(m_staDevices);
    for (std::size_t k = 0; k < nUavs; ++k)
    {
        m_uavAddresses.push_back(uavIf.GetAddress(k));
    }

    // UDP CBR uplink: each UE sends packetSize-byte datagrams at its demand.
    Ptr<UniformRandomVariable> jitter = CreateObject<UniformRandomVariable>();
    jitter->SetStream(stream++);
    if (m_assignStackStreams)
    {
        NodeContainer all(m_uav, m_stas);
        stream += internet.AssignStreams(all, stream);
    }
    m_ledger = std::make_unique<TrafficLedger>(m_active.size(),
                                               Seconds(m_spec.warmupS),
                                               Seconds(m_spec.durationS));
    m_clients.resize(m_active.size());
    m_demands.resize(m_active.size());
    for (std::size_t i = 0; i < m_active.size(); ++i)
    {
        // One sink (port) per UE, at its UAV, so that what it receives is that UE's.
        uint16_t port = static_cast<uint16_t>(9000 + i);
        m_ports.push_back(port);
        PacketSinkHelper sink("ns3::UdpSocketFactory",
                              InetSocketAddress(Ipv4Address::GetAny(), port));
        ApplicationContainer sinkApp = sink.Install(m_uav.Get(m_ueUav[i]));
        sinkApp.Start(Seconds(0.0));
        ConnectLedger(m_ledger.get(), i, m_staDevices.Get(i), sinkApp.Get(0));
        m_demands[i] = m_active[i]->demandMbps;
        m_startTimes.push_back(Seconds(jitter->GetValue(0.1, 0.2)));
        m_clients[i] =
            InstallClient(i, m_demands[i], m_startTimes[i], Seconds(m_spec.durationS));
    }

    m_mcsWindow.assign(m_active.size(), {});
    m_mcsSlot.assign(m_active.size(), {});
    m_lastCounters.assign(m_active.size(), UeCounters());
    m_lastDelays.assign(m_active.size(), 0);
    for (std::size_t i = 0; i < m_active.size(); ++i)
    {
        Ptr<WifiNetDevice> dev = DynamicCast<WifiNetDevice>(m_staDevices.Get(i));
        dev->GetPhy()->TraceConnectWithoutContext(
            "MonitorSnifferTx",
            MakeCallback(&ScenarioNetwork::CountTxMcs, this).Bind(i));
    }
}

Ptr<Application>
ScenarioNetwork::InstallClient(std::size_t i, double demandMbps, Time start, Time stop)
{
    Ipv4Address uavAddress = m_uavAddresses[m_ueUav[i]];
    double interval = m_spec.radio.packetSizeBytes * 8.0 / (demandMbps * 1e6);
    UdpClientHelper client(uavAddress, m_ports[i]);
    client.SetAttribute("MaxPackets", UintegerValue(std::numeric_limits<uint32_t>::max()));
    client.SetAttribute("Interval", TimeValue(Seconds(interval)));
    client.SetAttribute("PacketSize", UintegerValue(m_spec.radio.packetSizeBytes));
    ApplicationContainer app = client.Install(m_stas.Get(i));
    app.Start(start);
    app.Stop(stop);
    return app.Get(0);
}

void
ScenarioNetwork::CountTxMcs(std::size_t i,
                            Ptr<const Packet> /* packet */,
                            uint16_t /* channelFreqMhz */,
                            WifiTxVector txVector,
                            MpduInfo /* aMpdu */,
                            uint16_t /* staId */)
{
    WifiMode mode = txVector.GetMode();
    if (mode.GetModulationClass() != WIFI_MOD_CLASS_VHT)
    {
        return;
    }
    m_mcsSlot[i][mode.GetMcsValue()]++;
    if (Simulator::Now().GetSeconds() >= m_spec.warmupS)
    {
        m_mcsWindow[i][mode.GetMcsValue()]++;
    }
}

void
ScenarioNetwork::RunUntil(double timeS)
{
    NS_LOG_FUNCTION(this << timeS);
    NS_ABORT_MSG_UNLESS(m_built, "ScenarioNetwork::RunUntil before Build");
    Time until = Seconds(timeS);
    NS_ABORT_MSG_IF(until < Simulator::Now(),
                    "ScenarioNetwork::RunUntil(" << timeS << "): the simulation is already at "
                                                 << Simulator::Now().GetSeconds() << " s");
    m_started = true;
    Simulator::Stop(until - Simulator::Now());
    Simulator::Run();
}

double
ScenarioNetwork::Now() const
{
    return Simulator::Now().GetSeconds();
}

std::size_t
ScenarioNetwork::GetNUes() const
{
    return m_active.size();
}

std::string
ScenarioNetwork::GetUeId(std::size_t i) const
{
    return m_active.at(i)->id;
}

namespace
{

void
SetMotion(Ptr<Node> node, const Vector& position, const Vector& velocity, bool mobile)
{
    Ptr<MobilityModel> mob = node->GetObject<MobilityModel>();
    mob->SetPosition(position);
    Ptr<ConstantVelocityMobilityModel> cv = DynamicCast<ConstantVelocityMobilityModel>(mob);
    if (cv)
    {
        cv->SetVelocity(velocity);
    }
    else
    {
        NS_ABORT_MSG_IF(velocity.GetLength() > 0 && !mobile,
                        "ScenarioNetwork: a velocity needs the attribute MobileNodes");
    }
}

} // namespace

void
ScenarioNetwork::SetUeMotion(std::size_t i, const Vector& position, const Vector& velocity)
{
    SetMotion(m_stas.Get(i), position, velocity, m_mobileNodes);
}

void
ScenarioNetwork::SetUavMotion(std::size_t k, const Vector& position, const Vector& velocity)
{
    SetMotion(m_uav.Get(k), position, velocity, m_mobileNodes);
}

Vector
ScenarioNetwork::GetUePosition(std::size_t i) const
{
    return m_stas.Get(i)->GetObject<MobilityModel>()->GetPosition();
}

Vector
ScenarioNetwork::GetUavPosition(std::size_t k) const
{
    return m_uav.Get(k)->GetObject<MobilityModel>()->GetPosition();
}

std::size_t
ScenarioNetwork::GetNUavs() const
{
    return m_uav.GetN();
}

std::size_t
ScenarioNetwork::GetUeUav(std::size_t i) const
{
    return m_ueUav.at(i);
}

void
ScenarioNetwork::SetDemand(std::size_t i, double demandMbps)
{
    NS_LOG_FUNCTION(this << i << demandMbps);
    NS_ABORT_MSG_IF(demandMbps < 0 || !std::isfinite(demandMbps),
                    "ScenarioNetwork::SetDemand: a demand is a finite number >= 0");
    const double old = m_demands.at(i);
    if (demandMbps == old)
    {
        return;
    }
    m_demands[i] = demandMbps;
    const double bits = m_spec.radio.packetSizeBytes * 8.0;
    if (!m_started)
    {
        // Not initialised yet: the client starts (or never starts) as set now.
        if (demandMbps == 0)
        {
            m_clients[i]->SetStartTime(Seconds(m_spec.durationS + kSilentIntervalS));
        }
        else
        {
            m_clients[i]->SetAttribute("Interval", TimeValue(Seconds(bits / (demandMbps * 1e6))));
            if (old == 0)
            {
                m_clients[i]->SetStartTime(m_startTimes[i]);
            }
        }
        return;
    }
    if (demandMbps == 0)
    {
        m_clients[i]->SetAttribute("Interval", TimeValue(Seconds(kSilentIntervalS)));
    }
    else if (old > 0)
    {
        m_clients[i]->SetAttribute("Interval", TimeValue(Seconds(bits / (demandMbps * 1e6))));
    }
    else
    {
        // The old client waits out its silent interval; a new one sends from now.
        Time left = Seconds(m_spec.durationS) - Simulator::Now();
        if (left.IsStrictlyPositive())
        {
            m_clients[i] = InstallClient(i, demandMbps, Seconds(0), left);
        }
    }
}

double
ScenarioNetwork::GetDemand(std::size_t i) const
{
    return m_demands.at(i);
}

double
ScenarioNetwork::GetNoiseDbm() const
{
    // InterferenceHelper::CalculateSnr's own constants: k = 1.3803e-23 J/K, T = 290 K
    // (-173.976 dBm/Hz, not the textbook -174), so that snr_db is the SNR ns-3 decides on
    static const double kBoltzmann = 1.3803e-23;
    static const double kTemperatureK = 290.0;
    Ptr<WifiPhy> apPhy = DynamicCast<WifiNetDevice>(m_uavDevices.Get(0))->GetPhy();
    const double thermalW = kBoltzmann * kTemperatureK * apPhy->GetChannelWidth() * 1e6;
    return 10.0 * std::log10(thermalW * 1e3) + m_spec.radio.rxNoiseFigureDb;
}

LinkState
ScenarioNetwork::GetLink(std::size_t i) const
{
    const std::size_t k = m_ueUav.at(i);
    Ptr<ObstacleAwarePropagationLossModel> loss = m_uavLoss[k];
    Ptr<MobilityModel> uavMob = m_uav.Get(k)->GetObject<MobilityModel>();
    Ptr<MobilityModel> ueMob = m_stas.Get(i)->GetObject<MobilityModel>();
    const RadioSpec& radio = m_spec.radio;
    LinkState link;
    // Uplink: the UE transmits (ns-3 passes the sender first; it matters for
    // ItuR1411NlosOverRooftop when the UAV is below the rooftop level).
    link.pathLossDb = loss->GetLoss(ueMob, uavMob);
    link.rxPowerDbm = radio.txPowerDbm + radio.txGainDbi + radio.rxGainDbi - link.pathLossDb;
    link.snrDb = link.rxPowerDbm - GetNoiseDbm();
    link.los = loss->IsLineOfSight(uavMob, ueMob);
    link.distanceM = uavMob->GetDistanceFrom(ueMob);
    return link;
}

std::vector<SlotStats>
ScenarioNetwork::EndSlot()
{
    std::vector<SlotStats> out(m_active.size());
    for (std::size_t i = 0; i < m_active.size(); ++i)
    {
        const UeCounters& now = m_ledger->Get(i);
        UeCounters& last = m_lastCounters[i];
        SlotStats& s = out[i];
        s.txPackets = now.txPackets - last.txPackets;
        s.rxPackets = now.rxPackets - last.rxPackets;
        s.rxBytes = now.rxBytes - last.rxBytes;
        s.lostPackets = (now.queueDrops + now.macDrops + now.arpDrops) -
                        (last.queueDrops + last.macDrops + last.arpDrops);
        std::size_t from = m_lastDelays[i];
        std::size_t to = now.delaysS.size();
        if (to > from)
        {
            double sum = std::accumulate(now.delaysS.begin() + from, now.delaysS.begin() + to, 0.0);
            s.meanDelayMs = sum / (to - from) * 1e3;
        }
        s.mcs = MostUsed(m_mcsSlot[i]);
        m_mcsSlot[i].clear();
        last.txPackets = now.txPackets;
        last.rxPackets = now.rxPackets;
        last.rxBytes = now.rxBytes;
        last.queueDrops = now.queueDrops;
        last.macDrops = now.macDrops;
        last.arpDrops = now.arpDrops;
        m_lastDelays[i] = to;
    }
    return out;
}

const TrafficLedger&
ScenarioNetwork::GetLedger() const
{
    return *m_ledger;
}

int
ScenarioNetwork::GetWindowMcs(std::size_t i) const
{
    return MostUsed(m_mcsWindow.at(i));
}

Ptr<ObstacleAwarePropagationLossModel>
ScenarioNetwork::GetUavLossModel(std::size_t k) const
{
    return m_uavLoss.at(k);
}

uint64_t
ScenarioNetwork::GetLosDecisionCount() const
{
    uint64_t n = 0;
    for (const auto& [ch, loss] : m_losses)
    {
        n += loss->GetDecisionCount();
    }
    return n;
}

NodeContainer
ScenarioNetwork::GetUavNodes() const
{
    return m_uav;
}

NodeContainer
ScenarioNetwork::GetUeNodes() const
{
    return m_stas;
}

NetDeviceContainer
ScenarioNetwork::GetUavDevices() const
{
    return m_uavDevices;
}

NetDeviceContainer
ScenarioNetwork::GetUeDevices() const
{
    return m_staDevices;
}

const std::vector<const UeSpec*>&
ScenarioNetwork::GetActiveUes() const
{
    return m_active;
}

const std::vector<std::string>&
ScenarioNetwork::GetIdleUes() const
{
    return m_idle;
}

const ItuParameters&
ScenarioNetwork::GetItuParameters() const
{
    return m_itu;
}

} // namespace vtopa
} // namespace ns3
