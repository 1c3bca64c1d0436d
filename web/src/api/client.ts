// Typed fetch wrapper for the uwbd REST API. Every call sends `Authorization: Bearer <token>`; a
// non-2xx answer becomes an ApiError whose message is the server's (docs/api.md ErrorBody) prefixed
// with the method and path. Paths are absolute on the page's origin (/v1/...). Main thread only.

export class ApiError extends Error {
  constructor(
    message: string,
    readonly status: number, // HTTP status; 0 = no answer (network)
    readonly grpcCode: string,
  ) {
    super(message);
    this.name = 'ApiError';
  }
}

/** The message for a failed call: the ErrorBody's message when the body is one, else the status text. */
export function errorMessage(method: string, path: string, status: number, statusText: string, body: string): ApiError {
  let message = '';
  let grpc = '';
  try {
    const j = JSON.parse(body) as { message?: unknown; grpc_code?: unknown };
    if (typeof j.message === 'string') message = j.message;
    if (typeof j.grpc_code === 'string') grpc = j.grpc_code;
  } catch {
    // not JSON: use the text below
  }
  if (!message) message = body.trim().slice(0, 200) || statusText || 'request failed';
  const where = `${method} ${path.split('?')[0]}`;
  const tail = grpc ? `HTTP ${status} ${grpc}` : `HTTP ${status}`;
  return new ApiError(`${message} (${where}: ${tail})`, status, grpc);
}

export type FetchFn = (input: string, init?: RequestInit) => Promise<Response>;

export class ApiClient {
  constructor(
    private readonly getToken: () => string | null,
    private readonly fetchFn: FetchFn = (i, init) => fetch(i, init),
  ) {}

  request<T>(method: string, path: string, body?: unknown): Promise<T> {
    return this.send<T>(method, path, body === undefined ? undefined : JSON.stringify(body), body === undefined ? undefined : 'application/json');
  }

  /** A raw body (e.g. a firmware image file, `application/octet-stream`): fetch streams a Blob as is. */
  upload<T>(path: string, body: Blob, contentType = 'application/octet-stream'): Promise<T> {
    return this.send<T>('POST', path, body, contentType);
  }

  private async send<T>(method: string, path: string, body: BodyInit | undefined, contentType: string | undefined): Promise<T> {
    const headers: Record<string, string> = { Accept: 'application/json' };
    const token = this.getToken();
    if (token) headers.Authorization = `Bearer ${token}`;
    if (contentType) headers['Content-Type'] = contentType;
    let res: Response;
    try {
      res = await this.fetchFn(path, { method, headers, body });
    } catch (e) {
      throw new ApiError(`uwbd unreachable (${method} ${path.split('?')[0]}: ${(e as Error).message})`, 0, 'UNAVAILABLE');
    }
    const text = await res.text();
    if (!res.ok) throw errorMessage(method, path, res.status, res.statusText, text);
    if (text === '') return {} as T;
    try {
      return JSON.parse(text) as T;
    } catch {
      throw new ApiError(`bad JSON in the answer (${method} ${path.split('?')[0]})`, res.status, '');
    }
  }

  get<T>(path: string): Promise<T> {
    return this.request<T>('GET', path);
  }
  post<T>(path: string, body: unknown = {}): Promise<T> {
    return this.request<T>('POST', path, body);
  }
  patch<T>(path: string, body: unknown): Promise<T> {
    return this.request<T>('PATCH', path, body);
  }
  put<T>(path: string, body: unknown): Promise<T> {
    return this.request<T>('PUT', path, body);
  }
  del<T>(path: string): Promise<T> {
    return this.request<T>('DELETE', path);
  }
}

/** Percent-encodes one path segment (anchor ids may hold ':' and '.'). */
export function seg(s: string): string {
  return encodeURIComponent(s);
}
