// Login: the bearer token (uwb_<id>_<secret>) checked against GET /v1/sites, kept in localStorage
// key `uwb.token`. A refused token shows the server's message.
import type { App, View } from '../app';
import { ApiClient } from '../api/client';
import { h } from '../ui/dom';

export class LoginView implements View {
  readonly el: HTMLElement;
  private readonly input: HTMLInputElement;
  private readonly error: HTMLElement;
  private readonly submit: HTMLButtonElement;

  constructor(private readonly app: App) {
    this.input = h('input', {
      id: 'login-token', testid: 'login-token', type: 'password', autocomplete: 'current-password',
      required: true, spellcheck: 'false', placeholder: 'uwb_…',
    });
    this.error = h('p', { testid: 'login-error', class: 'error', role: 'alert', hidden: true });
    this.submit = h('button', { type: 'submit', testid: 'login-submit' }, 'Log in');
    const form = h('form', { class: 'login-form', 'aria-labelledby': 'login-title' },
      h('h1', { id: 'login-title' }, 'uwb-rtls dashboard'),
      h('input', { type: 'text', name: 'username', autocomplete: 'username', value: 'api-token', hidden: true, 'aria-hidden': 'true', tabindex: '-1' }),
      h('label', { for: 'login-token' }, 'API token'),
      this.input,
      h('p', { class: 'hint' }, 'An admin token is in <state-dir>/admin.token on the gateway; ',
        'make others with “uwbctl tokens create NAME --role operator”.'),
      this.submit,
      this.error);
    form.addEventListener('submit', (ev) => {
      ev.preventDefault();
      void this.tryLogin();
    });
    this.el = h('section', { class: 'view view-login' }, form);
  }

  setMessage(message: string): void {
    this.error.textContent = message;
    this.error.hidden = !message;
  }

  private async tryLogin(): Promise<void> {
    const token = this.input.value.trim();
    if (!token) {
      this.setMessage('Enter a token.');
      return;
    }
    this.submit.disabled = true;
    try {
      await new ApiClient(() => token).get('/v1/sites');
      this.setMessage('');
      this.input.value = '';
      this.app.login(token);
    } catch (e) {
      this.setMessage((e as Error).message);
    } finally {
      this.submit.disabled = false;
    }
  }

  show(): void {
    this.input.focus();
  }
  hide(): void {}
}
