// The rig preview (app::previewOnRig): the device logic on the nonlinear plant in virtual time,
// as the Control page runs it before an upload.
#include <QTest>
#include <cmath>

#include "app/sim/rig_preview.hpp"
#include "firmware/rig_model.hpp"

using namespace motorlab::app;
namespace proto = motorlab::protocol;

class TestRigPreview : public QObject {
  Q_OBJECT

  static proto::SetReference step(float metres) {
    proto::SetReference r;
    r.kind = proto::ReferenceKind::kStep;
    r.amplitude = metres;
    return r;
  }

 private slots:
  void aSensorlessStepLandsOnTheReference() {
    // GIVEN the rig's linear model (no friction, no dead band), the Table 1 MPC and the
    // sensorless estimator, as the Control page previews a design
    // WHEN the preview runs a 2 m step for 10 s
    const RigPreview p =
        previewOnRig(motorlab::test::rigLinearModel(), proto::SetMpc{}, {}, step(2.0f), 10.0);
    // THEN it gives one closed-loop sample per period and the wheel, judged by its encoder, ends
    // within issue 7's sensorless step target (final error <= 0.10 m)
    QVERIFY2(p.ok(), qPrintable(p.error));
    QCOMPARE(p.samples.size(), std::size_t{500});
    for (const proto::Telemetry& t : p.samples) QCOMPARE(t.mode, proto::Mode::kClosedLoop);
    QVERIFY2(std::abs(p.samples.back().measuredPosition - 2.0f) <= 0.10f,
             qPrintable(QString::number(p.samples.back().measuredPosition)));
    QCOMPARE(p.samples.back().reference, 2.0f);
  }

  void aRefusedCommandIsNamedWithTheDevicesReason() {
    proto::SetMpc beyondTheDevice;
    beyondTheDevice.np = 55;  // the wire carries Np <= 60, the device takes Np <= 50
    RigPreview p =
        previewOnRig(motorlab::test::rigLinearModel(), beyondTheDevice, {}, step(2.0f), 5.0);
    QVERIFY(!p.ok());
    QVERIFY(p.samples.empty());
    QVERIFY2(p.error.startsWith("the device logic refused SET_MPC: "), qPrintable(p.error));
    QVERIFY2(p.error.contains("Np"), qPrintable(p.error));
    QVERIFY(!p.fault.has_value());
    // One the protocol cannot carry is named by its field without reaching the device.
    proto::SetMpc tooLong;
    tooLong.np = 200;
    p = previewOnRig(motorlab::test::rigLinearModel(), tooLong, {}, step(2.0f), 5.0);
    QVERIFY2(p.error.startsWith("SET_MPC cannot be sent: Np = 200"), qPrintable(p.error));
  }
};

QTEST_GUILESS_MAIN(TestRigPreview)
#include "test_rig_preview.moc"
