#include "ui/key_filter.hpp"

#include <QAbstractSpinBox>
#include <QApplication>
#include <QComboBox>
#include <QGuiApplication>
#include <QKeyEvent>
#include <QLineEdit>
#include <QPlainTextEdit>
#include <QTextEdit>
#include <QWidget>
#include <QWindow>
#include <cstring>

namespace vap::ui {
namespace {

// The drive key's letter, or 0 when `key` is not one.
char drive_letter(int key) {
  if (key < Qt::Key_A || key > Qt::Key_Z) return 0;
  const char c = static_cast<char>('A' + (key - Qt::Key_A));
  return std::strchr(KeyFilter::kDriveKeys, c) != nullptr ? c : 0;
}

bool is_key_event(const QEvent* event) {
  const QEvent::Type t = event->type();
  return t == QEvent::ShortcutOverride || t == QEvent::KeyPress || t == QEvent::KeyRelease;
}

}  // namespace

KeyFilter::KeyFilter(QWidget* window) : QObject(window), window_(window) {
  connect(qApp, &QGuiApplication::focusWindowChanged, this, &KeyFilter::on_focus_window_changed);
}

bool KeyFilter::is_text_editing(const QWidget* widget) {
  if (const auto* e = qobject_cast<const QLineEdit*>(widget)) return !e->isReadOnly();
  if (const auto* e = qobject_cast<const QTextEdit*>(widget)) return !e->isReadOnly();
  if (const auto* e = qobject_cast<const QPlainTextEdit*>(widget)) return !e->isReadOnly();
  if (const auto* e = qobject_cast<const QAbstractSpinBox*>(widget)) return !e->isReadOnly();
  if (const auto* e = qobject_cast<const QComboBox*>(widget)) return e->isEditable();
  return false;
}

bool KeyFilter::is_ours(const QWidget* widget) const {
  for (const QWidget* w = widget; w != nullptr; w = w->parentWidget())
    if (w == window_) return true;
  return false;
}

bool KeyFilter::first_delivery(QWidget* receiver, const QEvent* event) {
  const bool hop = event == last_event_ && event->type() == last_type_ && last_receiver_ != nullptr &&
                   receiver == last_receiver_->parentWidget();
  last_event_ = event;
  last_type_ = event->type();
  last_receiver_ = receiver;
  return !hop;
}

bool KeyFilter::eventFilter(QObject* watched, QEvent* event) {
  if (!is_key_event(event)) return false;
  // Key events reach the QWindow first, then the widget: act on the widget.
  auto* receiver = qobject_cast<QWidget*>(watched);
  if (receiver == nullptr || !is_ours(receiver) || !first_delivery(receiver, event)) return false;
  const auto& key = static_cast<const QKeyEvent&>(*event);
  const Action action = event->type() == QEvent::KeyRelease
                            ? on_release(key)
                            : on_press(receiver, key, event->type() == QEvent::ShortcutOverride);
  if (action == Action::kPass) return false;
  // Accepting the override claims the key from every shortcut; the KeyPress
  // that follows is consumed here too.
  event->accept();
  return true;
}

bool KeyFilter::acts_once(int key, bool shortcut_override) {
  if (shortcut_override) {
    override_key_ = key;
    return true;
  }
  const bool acted = override_key_ == key;
  override_key_ = 0;
  return !acted;
}

KeyFilter::Action KeyFilter::on_press(QWidget* receiver, const QKeyEvent& key, bool shortcut_override) {
  const int k = key.key();
  const bool typing = is_text_editing(receiver);
  const bool once = !key.isAutoRepeat();
  if (k == Qt::Key_Space) {
    if (once && acts_once(k, shortcut_override)) emit estop_pressed();
    return typing ? Action::kPass : Action::kConsume;
  }
  // The other keys belong to the main window; its dialogs and popups keep
  // Return, letters and R for themselves.
  if (typing || receiver->window() != window_) return Action::kPass;
  const Qt::KeyboardModifiers mods = key.modifiers() & ~Qt::KeypadModifier;
  if ((k == Qt::Key_Return || k == Qt::Key_Enter) && mods == Qt::NoModifier) {
    if (once && acts_once(k, shortcut_override)) emit start_pressed();
    return Action::kConsume;
  }
  if ((mods & ~Qt::ShiftModifier) != Qt::NoModifier) return Action::kPass;  // Ctrl+R and the like: shortcuts
  if (k == Qt::Key_R) {
    if (once && acts_once(k, shortcut_override)) emit resume_pressed();
    return Action::kConsume;
  }
  const char letter = drive_letter(k);
  if (letter == 0) return Action::kPass;
  if (once && acts_once(k, shortcut_override)) {
    held_.insert(letter);
    emit drive_key(letter, true);
  }
  return Action::kConsume;
}

KeyFilter::Action KeyFilter::on_release(const QKeyEvent& key) {
  if (override_key_ == key.key()) override_key_ = 0;  // its KeyPress went to a shortcut
  const char letter = drive_letter(key.key());
  if (letter == 0 || !held_.contains(letter)) return Action::kPass;
  if (!key.isAutoRepeat()) {
    held_.remove(letter);
    emit drive_key(letter, false);
  }
  return Action::kConsume;
}

void KeyFilter::on_focus_window_changed(QWindow* focus_window) {
  const QWidget* active = nullptr;
  for (const QWidget* w : QApplication::topLevelWidgets())
    if (focus_window != nullptr && w->windowHandle() == focus_window) active = w;
  const bool focused = is_ours(active);
  if (focused == focused_) return;
  focused_ = focused;
  if (!focused) release_held_keys();
  emit window_focus_changed(focused);
}

void KeyFilter::release_held_keys() {
  const QSet<char> held = held_;
  held_.clear();
  for (const char letter : held) emit drive_key(letter, false);
}

}  // namespace vap::ui
