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
    m_loss = nullptr;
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

    m_loss = CreateObject<ObstacleAwarePropagationLossModel>();
    // The links' loss at the frequency the PHY really uses.
    m_loss->SetAttribute("Frequency", DoubleValue(radio.centreFrequencyMhz * 1e6));
    m_loss->SetAttribute("RooftopLevel", DoubleValue(m_itu.rooftopLevelM));
    m_loss->SetAttribute("StreetsWidth", DoubleValue(m_itu.streetWidthM));
    m_loss->SetAttribute("BuildingSeparation", DoubleValue(m_itu.buildingSeparationM));
    m_loss->SetAttribute("StreetsOrientation", DoubleValue(m_itu.streetOrientationDeg));
    m_loss->SetAttribute("BuildingsExtend", DoubleValue(m_itu.buildingsExtendM));
    m_loss->SetAttribute("Environment", StringValue(radio.environment));
    m_loss->SetAttribute("CitySize", StringValue(radio.citySize));
    for (const auto& b : m_spec.buildings)
    {
        m_loss->AddBuilding(b);
    }

    Ptr<YansWifiChannel> channel = CreateObject<YansWifiChannel>();
    channel->SetPropagationDelayModel(CreateObject<ConstantSpeedPropagationDelayModel>());
    channel->SetPropagationLossModel(m_loss);

    // Nodes: 0 = the UAV (AP), then one STA per UE with a demand.
    m_uav.Create(1);
    m_stas.Create(m_active.size());

    MobilityHelper mobility;
    mobility.SetMobilityModel(m_mobileNodes ? "ns3::ConstantVelocityMobilityModel"
                                            : "ns3::ConstantPositionMobilityModel");
    mobility.Install(m_uav);
    mobility.Install(m_stas);
    m_uav.Get(0)->GetObject<MobilityModel>()->SetPosition(m_spec.uav);
    for (std::size_t i = 0; i < m_active.size(); ++i)
    {
        m_stas.Get(i)->GetObject<MobilityModel>()->SetPosition(m_active[i]->position);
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
    m_staDevices = wifi.Install(phy, mac, m_stas);
    mac.SetType("ns3::ApWifiMac", "Ssid", SsidValue(ssid));
    m_uavDevices = wifi.Install(phy, mac, m_uav);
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
    Ipv4AddressHelper addresses("10.1.0.0", "255.255.0.0");
    addresses.Assign(m_uavDevices);
    addresses.Assign(m_staDevices);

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
        // One sink (port) per UE, so that what it receives is that UE's.
        uint16_t port = static_cast<uint16_t>(9000 + i);
        m_ports.push_back(port);
        PacketSinkHelper sink("ns3::UdpSocketFactory",
                              InetSocketAddress(Ipv4Address::GetAny(), port));
        ApplicationContainer sinkApp = sink.Install(m_uav.Get(0));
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
    Ptr<Ipv4> ip = m_uav.Get(0)->GetObject<Ipv4>();
    Ipv4Address uavAddress = ip->GetAddress(ip->GetInterfaceForDevice(m_uavDevices.Get(0)), 0)
                                 .GetLocal();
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
ScenarioNetwork::SetUavMotion(const Vector& position, const Vector& velocity)
{
    SetMotion(m_uav.Get(0), position, velocity, m_mobileNodes);
}

Vector
ScenarioNetwork::GetUePosition(std::size_t i) const
{
    return m_stas.Get(i)->GetObject<MobilityModel>()->GetPosition();
}

Vector
ScenarioNetwork::GetUavPosition() const
{
    return m_uav.Get(0)->GetObject<MobilityModel>()->GetPosition();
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
    Ptr<WifiPhy> apPhy = DynamicCast<WifiNetDevice>(m_uavDevices.Get(0))->GetPhy();
    return -174.0 + 10.0 * std::log10(apPhy->GetChannelWidth() * 1e6) +
           m_spec.radio.rxNoiseFigureDb;
}

LinkState
ScenarioNetwork::GetLink(std::size_t i) const
{
    Ptr<MobilityModel> uavMob = m_uav.Get(0)->GetObject<MobilityModel>();
    Ptr<MobilityModel> ueMob = m_stas.Get(i)->GetObject<MobilityModel>();
    const RadioSpec& radio = m_spec.radio;
    LinkState link;
    // Uplink: the UE transmits (ns-3 passes the sender first; it matters for
    // ItuR1411NlosOverRooftop when the UAV is below the rooftop level).
    link.pathLossDb = m_loss->GetLoss(ueMob, uavMob);
    link.rxPowerDbm = radio.txPowerDbm + radio.txGainDbi + radio.rxGainDbi - link.pathLossDb;
    link.snrDb = link.rxPowerDbm - GetNoiseDbm();
    link.los = m_loss->IsLineOfSight(uavMob, ueMob);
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
ScenarioNetwork::GetLossModel() const
{
    return m_loss;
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
