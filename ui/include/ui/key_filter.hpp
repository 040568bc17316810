// The station's keyboard, read where no widget can eat it: an event filter on
// the QApplication (MainWindow installs it on qApp and removes it in its
// destructor). Window shortcuts (QShortcut) lose keys to whatever widget has
// focus: a line edit or a spin box accepts the ShortcutOverride of Space and
// Return, so an e-stop shortcut did nothing while the operator typed a note.
// An application event filter sees every key event before any widget does.
//
// Which events count: key events delivered to the station window or to any
// window whose parent chain leads to it (its message boxes, file dialogs,
// combo box popups). A key event that a widget ignores travels up to its
// parents and passes this filter again at each one; only its first delivery
// is acted on. A press arrives as a ShortcutOverride and then (unless a
// shortcut took it) as a KeyPress; the filter acts on the first of the two,
// so a physical press acts once. Auto-repeated presses and releases never act.
//
// Keys:
//   Space      e-stop, from ANY focus: text fields, spin boxes, combo boxes,
//              buttons, sliders, every tab, and the window's dialogs. Choice:
//              the e-stop always wins, and in a text-editing widget the space
//              is still typed (so a note reads as written); anywhere else the
//              key is consumed, so that Space never also clicks the focused
//              button (e.g. "Yes" in a confirmation) or toggles a radio button.
//   Return / Enter   start a trial, only in the main window and when focus is
//              not in a text-editing widget (there Return belongs to the
//              widget: the notes field adds its note); consumed then.
//   I J K L U O M G T   keyboard drive keys (press and release), only in the
//              main window and not while typing; consumed, so they trigger
//              nothing else. A release is reported for every reported press
//              whatever the focus by then, and all held keys are released
//              when the station loses activation (a key must never stay held).
//   R          resume the robot (only in the main window, not while typing;
//              Ctrl+R stays the e-stop reset shortcut of MainWindow).
// "Text-editing widget": an editable QLineEdit, QTextEdit, QPlainTextEdit,
// QAbstractSpinBox (the plan level box) or editable QComboBox.
//
// Activation: window_focus_changed(bool) when the active window changes
// between one of the station's windows (main window or its dialogs) and
// anything else (another application, no window), from
// QGuiApplication::focusWindowChanged. The keyboard is a dead-man device: the
// station zeroes keyboard motion while it is not focused.
//
// Threads: GUI thread only.
#pragma once

#include <QObject>
#include <QPointer>
#include <QSet>

class QEvent;
class QKeyEvent;
class QWidget;
class QWindow;

namespace vap::ui {

class KeyFilter : public QObject {
  Q_OBJECT
 public:
  // The drive keys, as upper-case letters.
  static constexpr const char* kDriveKeys = "IJKLUOMGT";

  // `window`: the station's main window (also the filter's parent).
  explicit KeyFilter(QWidget* window);

  bool eventFilter(QObject* watched, QEvent* event) override;
  // One of the station's windows is active (as last reported).
  bool focused() const { return focused_; }

  // True when `widget` takes typed text (see the header comment).
  static bool is_text_editing(const QWidget* widget);

 signals:
  void estop_pressed();
  void start_pressed();
  void resume_pressed();
  void drive_key(char letter, bool pressed);
  void window_focus_changed(bool focused);

 private:
  enum class Action { kPass, kConsume };

  bool is_ours(const QWidget* widget) const;
  bool first_delivery(QWidget* receiver, const QEvent* event);
  Action on_press(QWidget* receiver, const QKeyEvent& key, bool shortcut_override);
  Action on_release(const QKeyEvent& key);
  bool acts_once(int key, bool shortcut_override);
  void on_focus_window_changed(QWindow* focus_window);
  void release_held_keys();

  QWidget* window_;
  // The last key event seen and where: a propagation hop is the same event
  // at the previous receiver's parent.
  const QEvent* last_event_ = nullptr;
  int last_type_ = 0;
  QPointer<QWidget> last_receiver_;
  // The key acted on at a ShortcutOverride whose KeyPress may follow.
  int override_key_ = 0;
  QSet<char> held_;  // drive keys reported pressed and not yet released
  bool focused_ = false;
};

}  // namespace vap::ui
