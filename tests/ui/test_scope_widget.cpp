// ScopeWidget with real widgets offscreen: bounded plotted points, pause keeps capturing,
// CSV export of the visible range, readout, capped redraw rate, value labels apart on a short
// scope.
#include <qcustomplot.h>
#include <QComboBox>
#include <QFile>
#include <QLabel>
#include <QTemporaryDir>
#include <QTest>

#include "ui/scope/scope_widget.hpp"

using motorlab::ui::ScopeWidget;

class TestScopeWidget : public QObject {
  Q_OBJECT

 private slots:
  void plottedPointsStayBoundedAtAnySampleCount() {
    ScopeWidget scope(QStringLiteral("test"), QStringLiteral("V"));
    scope.resize(800, 300);
    scope.show();
    QVERIFY(QTest::qWaitForWindowExposed(&scope));
    const int a = scope.addChannel(QStringLiteral("a"), QStringLiteral("V"), Qt::red);
    const int b = scope.addChannel(QStringLiteral("b"), QStringLiteral("V"), Qt::blue);
    scope.setTimeWindow(100.0);
    // 100 s at 1 kHz = 100 000 samples per channel, all visible.
    for (int i = 0; i < 100'000; ++i) {
      const double t = i * 1e-3;
      scope.append(a, t, std::sin(t));
      scope.append(b, t, (i == 55'555) ? 50.0 : 0.0);  // one spike
    }
    QVERIFY(scope.redrawNow());
    const auto columns = static_cast<std::size_t>(scope.plot()->axisRect()->width());
    QVERIFY(columns > 100);
    const std::size_t bound = 2 * (2 * columns + 2);  // two channels, 2 per column + neighbours
    QVERIFY2(scope.plottedPointCount() <= bound,
             qPrintable(QStringLiteral("%1 > %2").arg(scope.plottedPointCount()).arg(bound)));
    QVERIFY(scope.plottedPointCount() > columns);  // and it did draw something
    // The spike survived the decimation, and the value axis shows it.
    auto data = scope.plot()->graph(b)->data();
    bool spike = false;
    for (auto it = data->constBegin(); it != data->constEnd(); ++it) spike |= it->value == 50.0;
    QVERIFY(spike);
    QVERIFY(scope.plot()->yAxis->range().upper >= 50.0);
    // Nothing new: no redraw.
    QVERIFY(!scope.redrawNow());
  }

  // A short scope (the Track page's speed and duty at 1280 x 800) and the right-hand axis too:
  // the value labels stay at least a text line apart, where seven used to overlap; a tall one
  // keeps its five or more.
  void valueLabelsDoNotOverlapOnAShortScope() {
    const auto labelGap = [](QCPAxis* axis) {
      const QVector<double> ticks = axis->tickVector();
      double gap = 1e9;
      for (qsizetype i = 1; i < ticks.size(); ++i)
        gap = std::min(gap, std::abs(axis->coordToPixel(ticks[i]) - axis->coordToPixel(ticks[i - 1])));
      return gap;
    };
    for (const int height : {150, 500}) {
      ScopeWidget scope(QStringLiteral("speed"), QStringLiteral("speed [m/s]"));
      scope.resize(340, height);
      scope.show();
      QVERIFY(QTest::qWaitForWindowExposed(&scope));
      const int left = scope.addChannel(QStringLiteral("encoder"), QStringLiteral("m/s"), Qt::blue);
      const int right = scope.addChannel(QStringLiteral("solve time"), QStringLiteral("us"),
                                         QPen(Qt::red), ScopeWidget::Axis::kRight);
      for (int i = 0; i <= 1000; ++i) {
        scope.append(left, i * 0.02, -2.1 + 3.2 * std::sin(i * 0.01));
        scope.append(right, i * 0.02, 150.0 * (i % 7) / 6.0);
      }
      QVERIFY(scope.redrawNow());
      QTest::qWait(50);  // the replot the new tick count asks for
      for (QCPAxis* axis : {scope.plot()->yAxis, scope.plot()->yAxis2}) {
        const int line = QFontMetrics(axis->tickLabelFont()).height();
        QVERIFY2(axis->tickVector().size() >= (height > 300 ? 5 : 2),
                 qPrintable(QString::number(axis->tickVector().size())));
        QVERIFY2(labelGap(axis) >= line,
                 qPrintable(QStringLiteral("%1 px tall: labels %2 px apart, a line is %3 px")
                                .arg(scope.plot()->axisRect()->height())
                                .arg(labelGap(axis))
                                .arg(line)));
      }
    }
  }

  void pauseFreezesTheDisplayButKeepsCapturing() {
    ScopeWidget scope(QStringLiteral("test"), QStringLiteral("V"));
    scope.resize(600, 300);
    scope.show();
    QVERIFY(QTest::qWaitForWindowExposed(&scope));
    const int c = scope.addChannel(QStringLiteral("c"), QString(), Qt::red);
    scope.setTimeWindow(0.5);
    for (int i = 0; i <= 1000; ++i) scope.append(c, i * 1e-3, i);
    scope.redrawNow();
    scope.setPaused(true);
    for (int i = 1001; i <= 3000; ++i) scope.append(c, i * 1e-3, i);
    scope.redrawNow();
    QCOMPARE(scope.buffer(c).size(), std::size_t{3001});  // captured
    auto data = scope.plot()->graph(c)->data();
    QVERIFY(!data->isEmpty());
    QCOMPARE((data->constEnd() - 1)->key, 1.0);  // but shown up to t = 1 s only
    QCOMPARE(scope.visibleEnd(), 1.0);
    QCOMPARE(scope.plot()->xAxis->range().lower, 0.5);
    scope.setPaused(false);
    scope.redrawNow();
    QCOMPARE((scope.plot()->graph(c)->data()->constEnd() - 1)->key, 3.0);
  }

  void followTracksTheLatestAndAUserRangeStopsIt() {
    ScopeWidget scope(QStringLiteral("test"), QString());
    scope.resize(600, 300);
    scope.show();
    const int c = scope.addChannel(QStringLiteral("c"), QString(), Qt::red);
    scope.setTimeWindow(5.0);
    for (int i = 0; i <= 20000; ++i) scope.append(c, i * 1e-3, 0);
    scope.redrawNow();
    QCOMPARE(scope.plot()->xAxis->range().upper, 20.0);
    QCOMPARE(scope.plot()->xAxis->range().lower, 15.0);
    QVERIFY(scope.follow());
    scope.setVisibleRange(2.0, 4.0);
    QVERIFY(!scope.follow());
    for (int i = 20001; i <= 21000; ++i) scope.append(c, i * 1e-3, 0);
    scope.redrawNow();
    QCOMPARE(scope.plot()->xAxis->range().lower, 2.0);
    QCOMPARE(scope.plot()->xAxis->range().upper, 4.0);
    // Choosing a span in the tool bar follows again, over that span.
    auto* span = scope.findChild<QComboBox*>(QStringLiteral("scopeSpan"));
    QVERIFY(span);
    span->setCurrentIndex(span->findData(1));
    QVERIFY(scope.follow());
    QCOMPARE(scope.timeWindow(), 1.0);
    scope.redrawNow();
    QCOMPARE(scope.plot()->xAxis->range().lower, 20.0);
    QCOMPARE(scope.plot()->xAxis->range().upper, 21.0);
    // A wheel turn over the plot (a user zoom) also stops following.
    scope.setFollow(true);
    QWheelEvent wheel(QPointF(300, 150), scope.plot()->mapToGlobal(QPointF(300, 150)), QPoint(),
                      QPoint(0, 120), Qt::NoButton, Qt::NoModifier, Qt::NoScrollPhase, false);
    QApplication::sendEvent(scope.plot(), &wheel);
    QVERIFY(!scope.follow());
  }

  void csvExportWritesExactlyTheVisibleRange() {
    ScopeWidget scope(QStringLiteral("test"), QString());
    const int x = scope.addChannel(QStringLiteral("x"), QStringLiteral("m"), Qt::red);
    const int v = scope.addChannel(QStringLiteral("v"), QStringLiteral("m/s"), Qt::blue);
    for (int i = 0; i < 10000; ++i) scope.appendAll(i * 0.01, {i * 1.0, -i * 1.0});
    Q_UNUSED(x);
    Q_UNUSED(v);
    scope.setVisibleRange(12.0, 12.5);  // samples 1200..1250
    QTemporaryDir dir;
    const QString path = dir.filePath(QStringLiteral("visible.csv"));
    QVERIFY(scope.exportCsv(path));
    QFile f(path);
    QVERIFY(f.open(QIODevice::ReadOnly | QIODevice::Text));
    const QStringList lines =
        QString::fromUtf8(f.readAll()).split(QLatin1Char('\n'), Qt::SkipEmptyParts);
    QVERIFY(lines[0].startsWith(QLatin1Char('#')));
    QCOMPARE(lines[1], QStringLiteral("time_s,x [m],v [m/s]"));
    QCOMPARE(lines.size(), 2 + 51);
    const QStringList first = lines[2].split(QLatin1Char(','));
    QCOMPARE(first[0].toDouble(), 12.0);
    QCOMPARE(first[1].toDouble(), 1200.0);
    QCOMPARE(first[2].toDouble(), -1200.0);
    const QStringList last = lines.last().split(QLatin1Char(','));
    QCOMPARE(last[0].toDouble(), 12.5);
    QCOMPARE(last[1].toDouble(), 1250.0);
    // And a PNG of the same range.
    const QString png = dir.filePath(QStringLiteral("visible.png"));
    QVERIFY(scope.exportPng(png));
    QImage img(png);
    QVERIFY(!img.isNull());
    QCOMPARE(img.width(), 800);  // never shown: the default export size
    // The exported x range is the visible one.
    QCOMPARE(scope.plot()->xAxis->range().lower, 12.0);
    QCOMPARE(scope.plot()->xAxis->range().upper, 12.5);
    // An unwritable path fails with a message instead of throwing.
    QVERIFY(!scope.exportCsv(QStringLiteral("/nonexistent-dir/x.csv")));
    QVERIFY(!scope.errorString().isEmpty());
  }

  void readoutGivesTheNearestSampleOfEveryChannel() {
    ScopeWidget scope(QStringLiteral("test"), QString());
    scope.addChannel(QStringLiteral("duty"), QStringLiteral("%"), Qt::red);
    scope.addChannel(QStringLiteral("speed"), QStringLiteral("m/s"), Qt::blue);
    for (int i = 0; i < 100; ++i) scope.appendAll(i * 0.1, {i * 1.0, i * 0.5});
    const QString r = scope.readoutAt(2.04);  // nearest sample t = 2.0 (i = 20)
    QVERIFY2(r.contains(QStringLiteral("t = 2.040 s")), qPrintable(r));
    QVERIFY2(r.contains(QStringLiteral("duty = 20 %")), qPrintable(r));
    QVERIFY2(r.contains(QStringLiteral("speed = 10 m/s")), qPrintable(r));
  }

  void hoveringThePlotShowsTheReadout() {
    ScopeWidget scope(QStringLiteral("test"), QString());
    scope.resize(600, 300);
    scope.show();
    QVERIFY(QTest::qWaitForWindowExposed(&scope));
    scope.addChannel(QStringLiteral("duty"), QStringLiteral("%"), Qt::red);
    for (int i = 0; i <= 1000; ++i) scope.appendAll(i * 0.01, {i * 1.0});
    scope.redrawNow();
    QCustomPlot* plot = scope.plot();
    const QPoint centre = plot->axisRect()->rect().center();
    QTest::mouseMove(plot, centre);
    auto* readout = scope.findChild<QLabel*>(QStringLiteral("scopeReadout"));
    QVERIFY(readout);
    QTRY_VERIFY(readout->text().startsWith(QStringLiteral("t = ")));
    const double t = plot->xAxis->pixelToCoord(centre.x());
    QCOMPARE(readout->text(), scope.readoutAt(t));
    QVERIFY(readout->text().contains(QStringLiteral("duty = ")));
  }

  void redrawRateIsCappedWhileSamplesPourIn() {
    ScopeWidget scope(QStringLiteral("test"), QString());
    scope.resize(600, 300);
    scope.show();
    QVERIFY(QTest::qWaitForWindowExposed(&scope));
    const int c = scope.addChannel(QStringLiteral("c"), QString(), Qt::red);
    scope.setMaxRedrawRate(20);
    const quint64 before = scope.redrawCount();
    QElapsedTimer clock;
    clock.start();
    int i = 0;
    while (clock.elapsed() < 1000) {
      for (int k = 0; k < 10; ++k, ++i) scope.append(c, i * 1e-3, k);
      QTest::qWait(1);
    }
    const quint64 redraws = scope.redrawCount() - before;
    QVERIFY2(redraws >= 5 && redraws <= 22, qPrintable(QString::number(redraws)));
    QVERIFY(i > 1000);  // many more samples than redraws
  }
};

QTEST_MAIN(TestScopeWidget)
#include "test_scope_widget.moc"
