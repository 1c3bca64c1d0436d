import { describe, expect, it } from 'vitest';
import { covXY, crossCheckShort, deviceHex, deviceShort, estimateXY, isNoBoard, num, nsToSeconds, parsePositionUpdate, wrapped } from './json';
import { ApiClient, ApiError, errorMessage } from './client';

describe('JSON mapping helpers', () => {
  it('int64 strings, wrappers, enums', () => {
    expect(num('42')).toBe(42);
    expect(num(undefined, 7)).toBe(7);
    expect(num('x', -1)).toBe(-1);
    expect(wrapped(null)).toBeUndefined();
    expect(wrapped(0.1)).toBe(0.1);
    expect(wrapped({ value: 2 })).toBe(2);
    expect(crossCheckShort('CROSS_CHECK_DIVERGED')).toBe('diverged');
    expect(crossCheckShort('CROSS_CHECK_AGREE')).toBe('agree');
    expect(crossCheckShort(undefined)).toBe('no_data');
    expect(deviceHex('2')).toBe('0x0000000000000002');
    expect(deviceHex('0xdeca000000000001')).toBe('0xdeca000000000001');
    expect(deviceHex('0XDECA000000000001')).toBe('0xdeca000000000001');
    expect(deviceHex('16053643821715554305')).toBe('0xdeca000000000001');
    expect(deviceShort('16053643821715554305')).toBe('…0001');
    expect(deviceShort('0xdeca000000000001')).toBe('…0001');
    expect(deviceShort('2')).toBe('…0002');
    expect(deviceHex('18446744073709551615')).toBe('0xffffffffffffffff');
    expect(deviceHex('18446744073709551616')).toBe('18446744073709551616');
    expect(deviceHex('0x12345678901234567')).toBe('0x12345678901234567');
    expect(isNoBoard('0x0000000000000000')).toBe(true);
    expect(isNoBoard('0')).toBe(true);
    expect(isNoBoard('0xdeca000000000001')).toBe(false);
    expect(nsToSeconds('1765600000123456789')).toBeCloseTo(1765600000.123456789, 6);
  });

  it('covariance and estimates', () => {
    expect(covXY([1, 2, 3, 4, 5, 6])).toEqual({ xx: 1, xy: 2, yy: 4 });
    expect(covXY([])).toBeNull();
    expect(estimateXY({ valid: false, position: { x_m: 1, y_m: 2, z_m: 0 }, covariance_m2: [] })).toBeNull();
    expect(estimateXY({ valid: true, position: { x_m: 1, y_m: 2, z_m: 0 }, covariance_m2: [] })).toEqual({ x: 1, y: 2 });
  });

  it('parses a PositionUpdate frame and names bad ones', () => {
    const u = parsePositionUpdate('{"tag_id":"1","t_ns":"5","server":{"valid":true,"position":{"x_m":1,"y_m":2,"z_m":1},"covariance_m2":[0.01,0,0,0.01,0,0.04]},"cross_check":"CROSS_CHECK_AGREE","measurements":[{"anchor_device_id":"2","result":"fused","innovation_m":0.01,"test_ratio":0.2}],"dropped_before":"4"}');
    expect(u.tag_id).toBe('0x0000000000000001');
    expect(u.dropped_before).toBe('4');
    expect(u.measurements[0].anchor_device_id).toBe('0x0000000000000002');
    expect(u.tag).toBeNull();
    expect(() => parsePositionUpdate('{')).toThrow(/bad JSON/);
    expect(() => parsePositionUpdate('[]')).toThrow(/not an object/);
    expect(() => parsePositionUpdate('{"t_ns":"1"}')).toThrow(/tag_id/);
  });
});

describe('ApiClient', () => {
  it('turns the ErrorBody into the message, with where it failed', () => {
    const e = errorMessage('PATCH', '/v1/anchors/A9?x=1', 412, 'Precondition Failed', '{"code":412,"message":"anchor A9: version is 3, expected 2","grpc_code":"FAILED_PRECONDITION"}');
    expect(e.message).toBe('anchor A9: version is 3, expected 2 (PATCH /v1/anchors/A9: HTTP 412 FAILED_PRECONDITION)');
    expect(e.status).toBe(412);
    expect(errorMessage('GET', '/v1/x', 502, 'Bad Gateway', '').message).toBe('Bad Gateway (GET /v1/x: HTTP 502)');
  });

  it('sends the bearer token and JSON body, parses the answer', async () => {
    const calls: Array<{ url: string; init: RequestInit }> = [];
    const c = new ApiClient(() => 'uwb_t', async (url, init) => {
      calls.push({ url, init: init! });
      return new Response('{"anchor":{"id":"A1"},"config_revision":"7"}', { status: 200 });
    });
    const r = await c.patch<{ config_revision: string }>('/v1/anchors/A1', { x_m: 1 });
    expect(r.config_revision).toBe('7');
    expect((calls[0].init.headers as Record<string, string>).Authorization).toBe('Bearer uwb_t');
    expect(calls[0].init.method).toBe('PATCH');
    expect(calls[0].init.body).toBe('{"x_m":1}');
  });

  it('uploads a raw body as application/octet-stream and keeps the refusal message verbatim', async () => {
    const calls: Array<{ url: string; init: RequestInit }> = [];
    const refusal = 'firmware image refused: image signer is not a trusted release key (signer key id 02d9f92d9a199cda)';
    const c = new ApiClient(() => 'uwb_t', async (url, init) => {
      calls.push({ url, init: init! });
      return new Response(JSON.stringify({ code: 400, message: refusal, grpc_code: 'INVALID_ARGUMENT' }), { status: 400 });
    });
    const file = new Blob([new Uint8Array([1, 2, 3])]);
    const err = await c.upload('/v1/firmware', file).catch((e: unknown) => e);
    expect(calls[0].init.body).toBe(file);
    expect(calls[0].init.method).toBe('POST');
    expect((calls[0].init.headers as Record<string, string>)['Content-Type']).toBe('application/octet-stream');
    expect((err as ApiError).message).toBe(`${refusal} (POST /v1/firmware: HTTP 400 INVALID_ARGUMENT)`);
  });

  it('reports an unreachable server and a 401 as ApiError', async () => {
    const down = new ApiClient(() => null, async () => { throw new TypeError('Failed to fetch'); });
    await expect(down.get('/v1/sites')).rejects.toThrow(/uwbd unreachable/);
    const denied = new ApiClient(() => 'bad', async () => new Response('{"code":401,"message":"unknown token","grpc_code":"UNAUTHENTICATED"}', { status: 401 }));
    const err = await denied.get('/v1/sites').catch((e: unknown) => e);
    expect(err).toBeInstanceOf(ApiError);
    expect((err as ApiError).status).toBe(401);
    expect((err as ApiError).message).toMatch(/^unknown token/);
  });
});
